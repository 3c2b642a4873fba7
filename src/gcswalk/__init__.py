"""gcswalk: shortest walks in graphs of convex sets.

Build a :class:`GraphOfConvexSets`, optionally synthesize cost-to-go lower bounds once, and answer
walk queries.  The public API is re-exported here; modules starting with ``_`` are private.
"""

from ._conic import SolverPool, SolverSettings, Status
from .baselines.enumerate import EnumerationResult, enumerate_walks
from .costs import (
    NormCost,
    QuadraticCost,
    constant_cost,
    edge_l2_distance,
    edge_squared_distance,
    quadratic_on,
)
from .costtogo import (
    BellmanReport,
    CostToGo,
    PushUp,
    SynthesisOptions,
    check_bellman,
    synthesize_cost_to_go,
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
from .search import SearchOptions, WalkPlanner, shortest_walk
from .sets import (
    Box,
    CartesianProduct,
    ConvexSet,
    Ellipsoid,
    HPolytope,
    Intersection,
    Point,
    intersect,
)
from .symmetry import GraphAutomorphism, SymmetryGroup, check_automorphism
from .verify import Verification, verify_walk

__version__ = "0.1.0"

__all__ = [
    "BellmanReport",
    "Box",
    "CartesianProduct",
    "ConvexSet",
    "CostToGo",
    "Dynamics",
    "Edge",
    "Ellipsoid",
    "EnumerationResult",
    "FingerprintMismatchError",
    "GCSModelError",
    "GCSWalkError",
    "GraphAutomorphism",
    "GraphOfConvexSets",
    "HPolytope",
    "InfeasibleQueryError",
    "Intersection",
    "NormCost",
    "Point",
    "PushUp",
    "QuadraticCost",
    "SearchOptions",
    "SearchStats",
    "SolverError",
    "SolverPool",
    "SolverSettings",
    "Status",
    "SymmetryGroup",
    "SynthesisError",
    "SynthesisOptions",
    "Timings",
    "Verification",
    "Vertex",
    "WalkPlanner",
    "WalkResult",
    "__version__",
    "check_automorphism",
    "check_bellman",
    "constant_cost",
    "edge_l2_distance",
    "edge_squared_distance",
    "enumerate_walks",
    "intersect",
    "quadratic_on",
    "shortest_walk",
    "solve_restriction",
    "synthesize_cost_to_go",
    "verify_walk",
]
