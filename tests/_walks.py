"""Test helper: random vertex sequences through a graph (seeded by the caller's generator)."""

from __future__ import annotations


def random_walk(gcs, start: str, rng, max_steps: int, avoid: str) -> tuple[str, ...]:
    """``start`` followed by ``1 .. max_steps - 1`` random successors, never entering ``avoid``."""
    walk = [start]
    for _ in range(int(rng.integers(1, max_steps))):
        nxt = [v for v in gcs.successors(walk[-1]) if v != avoid]
        walk.append(nxt[rng.integers(len(nxt))])
    return tuple(walk)
