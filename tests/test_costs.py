import numpy as np
import pytest

from gcswalk import (
    GCSModelError,
    NormCost,
    QuadraticCost,
    constant_cost,
    edge_l2_distance,
    edge_squared_distance,
    quadratic_on,
)


def test_quadratic_value_and_matrix_agree():
    c = QuadraticCost([[2.0, 0.5], [0.5, 1.0]], [1.0, -1.0], 3.0)
    z = np.array([0.3, -0.7])
    M = c.matrix()
    xi = np.concatenate([[1.0], z])
    assert c(z) == pytest.approx(xi @ M @ xi)
    assert c(z) == pytest.approx(z @ c.Q @ z + c.q @ z + 3.0)


def test_edge_helpers():
    sq = edge_squared_distance(2, constant=1.0, weight=2.0)
    z = np.array([0.0, 0.0, 3.0, 4.0])
    assert sq(z) == pytest.approx(1 + 2 * 25)
    l2 = edge_l2_distance(2, edge_var_dim=1, weight=0.5)
    assert l2(np.array([0.0, 0.0, 9.0, 3.0, 4.0])) == pytest.approx(2.5)
    assert constant_cost(3, 2.5)(np.ones(3)) == 2.5
    q = quadratic_on(4, [1, 3], np.eye(2), c=1.0)
    assert q(np.array([9.0, 1.0, 9.0, 2.0])) == pytest.approx(6.0)


def test_psd_check_names_the_place():
    bad = QuadraticCost([[1.0, 0.0], [0.0, -0.3]])
    with pytest.raises(GCSModelError, match=r"edge \('a', 'b'\): cost matrix is not PSD"):
        bad.check("edge ('a', 'b')", 2)
    with pytest.raises(GCSModelError, match="expected 3"):
        bad.check("vertex 'v'", 3)


def test_bad_cost_data():
    with pytest.raises(GCSModelError, match="NaN"):
        QuadraticCost([[np.nan]])
    with pytest.raises(GCSModelError, match="weight"):
        NormCost([[1.0]], weight=-1.0)
