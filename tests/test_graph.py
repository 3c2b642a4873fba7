import numpy as np
import pytest

from gcswalk import (
    Box,
    Dynamics,
    GCSModelError,
    GraphOfConvexSets,
    HPolytope,
    Point,
    QuadraticCost,
    edge_squared_distance,
)
from gcswalk.problems.example1 import example1


def _two():
    g = GraphOfConvexSets()
    g.add_vertex("a", Box([0, 0], [1, 1]))
    g.add_vertex("b", Box([2, 0], [3, 1]))
    return g


def test_lookups_and_successors():
    g = example1()
    assert g.successors("a") == ("a", "b", "c")
    assert g.predecessors("b") == ("a", "c")
    assert g.edge("a", "b").z_dim == 4
    assert g.reachable_to("t") == {"s", "a", "b", "c", "t"}
    g.validate("t")


def test_fingerprint_is_stable_and_content_sensitive():
    assert example1().fingerprint() == example1().fingerprint()
    assert example1().fingerprint() != example1(plus_one=False).fingerprint()


def test_dynamics_rows():
    g = _two()
    e = g.add_edge("a", "b", edge_var_set=Box([-1], [1]),
                   dynamics=Dynamics([0], [[1.0, 0.0]], [[2.0]], [0.5]))
    H, k = e.equality_rows()
    z = np.array([0.2, 0.3, 0.1, 0.2 + 0.2 + 0.5, 7.0])
    np.testing.assert_allclose(H @ z, k)


@pytest.mark.parametrize(
    "build, match",
    [
        (lambda g: g.add_vertex("a", Box([0], [1])), "vertex 'a': duplicate"),
        (lambda g: g.add_edge("a", "zz"), "unknown vertex 'zz'"),
        (lambda g: g.add_vertex("u", HPolytope([[1.0, 0.0]], [1.0])),
         "vertex 'u': set is unbounded"),
        (lambda g: g.add_vertex("e", HPolytope([[1.0], [-1.0]], [0.0, -1.0])), "set is empty"),
        (lambda g: g.add_edge("a", "b", cost=QuadraticCost(np.diag([1.0, -1, 0, 0]))),
         r"edge \('a', 'b'\): cost matrix is not PSD"),
        (lambda g: g.add_edge("a", "b", cost=edge_squared_distance(3)),
         r"edge \('a', 'b'\): cost acts on 6 variables, expected 4"),
        (lambda g: g.add_edge("a", "b", inequalities=(np.ones((1, 3)), [1.0])),
         r"edge \('a', 'b'\): inequality matrix G has shape \(1, 3\)"),
        (lambda g: g.add_edge("a", "b", equalities=(np.ones((2, 4)), [1.0])),
         r"equality vector k has 1 entries, expected 2"),
        (lambda g: g.add_edge("a", "b", dynamics=Dynamics([5], [[1.0, 0.0]])), "out of range"),
        (lambda g: g.add_edge("a", "b", dynamics=Dynamics([0], [[1.0, 0.0]], [[1.0]])),
         "no edge variable"),
        (lambda g: g.add_edge("a", "b", inequalities=(np.full((1, 4), np.nan), [1.0])), "NaN"),
        (lambda g: g.add_vertex("p", Point([0.0]), cost=QuadraticCost(np.eye(2))),
         "vertex 'p': cost acts on 2 variables, expected 1"),
    ],
)
def test_bad_models_raise_with_names(build, match):
    g = _two()
    with pytest.raises(GCSModelError, match=match):
        build(g)


def test_duplicate_edge_and_target_out_edges():
    g = _two()
    g.add_edge("a", "b")
    with pytest.raises(GCSModelError, match="duplicate edge"):
        g.add_edge("a", "b")
    with pytest.raises(GCSModelError, match="target must have no out-edges"):
        g.validate("a")


def test_edge_dynamics_can_be_copied_to_another_edge():
    g = _two()
    e = g.add_edge("a", "b", dynamics=Dynamics([0], [[1.0, 0.0]], None, [1.0]))
    g.add_edge("b", "a", dynamics=e.dynamics)  # B stored as an empty (1, 0) matrix
    assert g.edge("b", "a").dynamics.B.shape == (1, 0)
