"""Exceptions raised by gcswalk.

Every error names the vertex, edge or field at fault so that a user can act on it.
"""

from __future__ import annotations

__all__ = [
    "FingerprintMismatchError",
    "GCSModelError",
    "GCSWalkError",
    "InfeasibleQueryError",
    "SolverError",
    "SynthesisError",
]


class GCSWalkError(Exception):
    """Base class of every error raised by gcswalk."""


class GCSModelError(GCSWalkError, ValueError):
    """The graph, a set, a cost or a constraint is malformed."""


class InfeasibleQueryError(GCSWalkError, ValueError):
    """A query cannot be posed: e.g. the source point lies outside its vertex set."""


class SolverError(GCSWalkError, RuntimeError):
    """A convex solver failed in a way that is not a certificate of infeasibility."""


class SynthesisError(GCSWalkError, RuntimeError):
    """The cost-to-go synthesis cannot be set up or its SDP failed."""


class FingerprintMismatchError(GCSWalkError, ValueError):
    """Saved data belongs to a different graph than the one supplied."""
