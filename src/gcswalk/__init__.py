"""gcswalk: shortest walks in graphs of convex sets.

Build a :class:`GraphOfConvexSets`, optionally synthesize cost-to-go lower bounds once, and answer
walk queries.  The public API is re-exported here; modules starting with ``_`` are private.
"""

from ._conic import SolverSettings, Status
from .costs import (
    NormCost,
    QuadraticCost,
    constant_cost,
    edge_l2_distance,
    edge_squared_distance,
    quadratic_on,
)
from .errors import (
    FingerprintMismatchError,
    GCSModelError,
    GCSWalkError,
    InfeasibleQueryError,
    SolverError,
    SynthesisError,
)
from .graph import Dynamics, Edge, GraphOfConvexSets, Vertex
from .restriction import solve_restriction
from .results import SearchStats, Timings, WalkResult
from .sets import Box, CartesianProduct, ConvexSet, Ellipsoid, HPolytope, Intersection, Point

__version__ = "0.1.0"

__all__ = [
    "Box",
    "CartesianProduct",
    "ConvexSet",
    "Dynamics",
    "Edge",
    "Ellipsoid",
    "FingerprintMismatchError",
    "GCSModelError",
    "GCSWalkError",
    "GraphOfConvexSets",
    "HPolytope",
    "InfeasibleQueryError",
    "Intersection",
    "NormCost",
    "Point",
    "QuadraticCost",
    "SearchStats",
    "SolverError",
    "SolverSettings",
    "Status",
    "SynthesisError",
    "Timings",
    "Vertex",
    "WalkResult",
    "__version__",
    "constant_cost",
    "edge_l2_distance",
    "edge_squared_distance",
    "quadratic_on",
    "solve_restriction",
]
