"""Command line: ``gcswalk demo NAME`` and ``gcswalk bench table1``.

Every demo returns one JSON object with at least the keys ``problem, graph {vertices, edges},
status, walk, cost, lower_bound, lower_bound_certified, verified, timings {wall_s, solver_s,
synthesis_s}, num_solves``.  Bad input prints the message (no traceback) and exits 2.
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import json
import math
import sys

from .errors import GCSWalkError

__all__ = ["DEMOS", "main"]

#: name -> (module, fixed keyword arguments, description)
DEMOS: dict[str, tuple[str, dict, str]] = {
    "example1": ("gcswalk.problems.example1", {},
                 "Example 1 / Fig. 2: the shortest walk revisits a region (5 vertices, 8 edges)"),
    "pendulum": ("gcswalk.problems.pendulum", {},
                 "inverted pendulum with a soft wall: contact-mode sequence (Fig. 4)"),
    "footstep-a": ("gcswalk.problems.footstep", {"figure": "a"},
                   "ZMP footstep planning on six stepping stones (Fig. 8a)"),
    "footstep-b": ("gcswalk.problems.footstep", {"figure": "b"},
                   "ZMP footstep planning with a missing stone, forcing a detour (Fig. 8b)"),
    "skill-chaining": ("gcswalk.problems.skill_chaining", {},
                       "suction-gripper skill chaining: pick, place and flip objects (Fig. 7)"),
    "arm-planar": ("gcswalk.problems.arm_planar", {},
                   "acceleration-limited point robot through a 2-D maze of boxes"),
    "iiwa": ("gcswalk.problems.iiwa", {},
             "KUKA iiwa among shelves and bins with acceleration limits (Fig. 6)"),
}


def _fmt(x, digits: int = 4) -> str:
    if x is None:
        return "-"
    if isinstance(x, float):
        return "inf" if not math.isfinite(x) else f"{x:.{digits}f}"
    return str(x)


def _print_summary(out: dict) -> None:
    t = out.get("timings", {})
    lines = [
        f"problem     {out.get('problem')}  "
        f"({out['graph']['vertices']} vertices, {out['graph']['edges']} edges)",
        f"status      {out.get('status')}   verified: {out.get('verified')}",
        f"walk        {' -> '.join(out.get('walk') or []) or '-'}",
        f"cost        {_fmt(out.get('cost'))}",
    ]
    if out.get("lower_bound") is not None:
        tag = "certified" if out.get("lower_bound_certified") else "NOT certified (surrogate)"
        lines.append(f"lower bound {_fmt(out['lower_bound'])}  ({tag})")
        if out.get("gap") is not None:
            lines.append(f"gap         {_fmt(out['gap'])}")
    lines.append(
        f"time        wall {_fmt(t.get('wall_s'))} s (headline), solver {_fmt(t.get('solver_s'))}"
        f" s, {out.get('num_solves')} convex programs"
    )
    if t.get("simulated_parallel_s") is not None:
        lines.append(
            f"            simulated 16-core solver time {_fmt(t['simulated_parallel_s'])} s "
            "(comparable with the paper only, not wall-clock)"
        )
    if t.get("synthesis_s") is not None:
        lines.append(f"synthesis   {_fmt(t['synthesis_s'])} s (offline, once per graph)")
    for key, value in out.items():
        if key in {"problem", "graph", "status", "walk", "cost", "lower_bound", "gap",
                   "lower_bound_certified", "verified", "timings", "num_solves", "stats",
                   "message", "trajectory"}:
            continue
        lines.append(f"{key:<11} {json.dumps(value, default=str)[:300]}")
    if out.get("message"):
        lines.append(f"note        {out['message']}")
    print("\n".join(lines))


def _run_demo(args: argparse.Namespace) -> int:
    if args.list or not args.name:
        for name, (_, _, desc) in DEMOS.items():
            print(f"{name:<16} {desc}")
        return 0
    if args.name not in DEMOS:
        raise GCSWalkError(f"unknown demo {args.name!r}; `gcswalk demo --list` lists them")
    module, fixed, _ = DEMOS[args.name]
    fn = importlib.import_module(module).run_demo
    params = inspect.signature(fn).parameters
    kwargs = dict(fixed)
    for key in ("plot", "seed", "instance", "lookahead"):
        value = getattr(args, key)
        if value is not None:
            if key not in params:
                raise GCSWalkError(f"demo {args.name!r} does not take --{key}")
            kwargs[key] = value
    out = fn(**kwargs)
    if args.json:
        print(json.dumps(out, default=_json_default))
    else:
        _print_summary(out)
        if args.plot:
            print(f"plot        written to {args.plot}")
    return 0


def _json_default(o):
    try:
        import numpy as np

        if isinstance(o, np.ndarray):
            return o.tolist()
        if isinstance(o, np.generic):
            return o.item()
    except ImportError:  # pragma: no cover
        pass
    return str(o)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="gcswalk", description="Shortest walks in graphs of "
                                "convex sets: demos and the paper's benchmarks.")
    sub = p.add_subparsers(dest="command", required=True)
    d = sub.add_parser("demo", help="run one of the paper's problems")
    d.add_argument("name", nargs="?", help="demo name (see --list)")
    d.add_argument("--list", action="store_true", help="list the demos")
    d.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    d.add_argument("--plot", metavar="FILE.png", help="write a picture of the solution")
    d.add_argument("--seed", type=int, help="seed of a random instance")
    d.add_argument("--instance", help="named instance (problem-specific)")
    d.add_argument("--lookahead", type=int, help="search lookahead k")
    d.set_defaults(func=_run_demo)
    try:
        from .bench import table1

        table1.add_parser(sub)
    except ImportError:  # the harness is optional while it is being built
        pass
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``gcswalk`` console script."""
    args = _parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except GCSWalkError as exc:
        print(f"gcswalk: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # pragma: no cover
        print("gcswalk: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
