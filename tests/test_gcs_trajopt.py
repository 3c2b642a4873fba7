"""Drake GcsTrajectoryOptimization + TOPP baseline (problems.md §3.9)."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from gcswalk import Box, GCSModelError, InfeasibleQueryError
from gcswalk.baselines.gcs_trajopt import TrajectorySamples, sample_bezier_trajectory

# iiwa14 limits, problems.md §3.3
V_IIWA = np.array([1.48353, 1.48353, 1.74533, 1.30900, 2.26893, 2.35619, 2.35619])
A_IIWA = np.array([8.57, 8.57, 8.74, 11.36, 12.23, 15.72, 15.72])

BOXES = [Box([0.0, 0.0], [2.0, 1.0]), Box([1.5, 0.0], [2.5, 3.0]), Box([1.5, 2.5], [4.0, 3.0])]
Q_START, Q_GOAL = np.array([0.2, 0.5]), np.array([3.8, 2.8])


def test_sample_bezier_trajectory_values():
    # q(t) on [0, 2]: quadratic Bézier 0, 1, 4 in s = t / 2  ->  q = 2 s + 2 s^2
    P = np.array([[0.0], [1.0], [4.0]])
    smp = sample_bezier_trajectory([P, np.array([[4.0], [5.0]])], [2.0, 1.0],
                                   samples_per_piece=5)
    assert isinstance(smp, TrajectorySamples)
    assert smp.t.shape == (10,) and smp.q.shape == (10, 1)
    s = smp.t[:5] / 2.0
    assert np.allclose(smp.q[:5, 0], 2 * s + 2 * s**2)
    assert np.allclose(smp.qd[:5, 0], (2 + 4 * s) / 2.0)
    assert np.allclose(smp.qdd[:5, 0], 1.0)
    # the join at t = 2 appears twice with one-sided velocities 3 and 1
    assert smp.t[4] == smp.t[5] == 2.0
    assert smp.qd[4, 0] == pytest.approx(3.0) and smp.qd[5, 0] == pytest.approx(1.0)
    assert smp.duration == pytest.approx(3.0)
    assert smp.velocity_ratio(3.0) == pytest.approx(1.0)
    assert smp.acceleration_ratio(2.0) == pytest.approx(0.5)
    with pytest.raises(GCSModelError):
        sample_bezier_trajectory([P], [0.0])


def test_retime_straight_line_is_bang_coast_bang():
    pytest.importorskip("toppra")
    from gcswalk.baselines.gcs_trajopt import retime_bezier_path

    # distance 1 at rest-to-rest, v_max 0.5, a_max 1: 0.5 s up, 1.5 s coasting, 0.5 s down
    res = retime_bezier_path([np.array([[0.0, 0.0], [1.0, 0.0]])], 0.5, 1.0)
    assert res.status == "solved"
    assert res.duration == pytest.approx(2.5, rel=5e-3)
    assert res.within_limits(1e-2)
    assert res.samples.q[0] == pytest.approx([0.0, 0.0]) and res.samples.q[-1] == pytest.approx(
        [1.0, 0.0], abs=1e-6)


@pytest.mark.drake
def test_planar_boxes_velocity_limited_then_topp():
    pytest.importorskip("pydrake")
    pytest.importorskip("toppra")
    from gcswalk.baselines.gcs_trajopt import solve_gcs_trajopt

    res = solve_gcs_trajopt(BOXES, Q_START, Q_GOAL, v_max=1.0, a_max=0.5, time_limit=30)
    assert res.status == "solved", res.message
    assert res.region_sequence == (0, 1, 2)
    assert len(res.control_points) == 3 and res.control_points[0].shape == (6, 2)
    for i, P in zip(res.region_sequence, res.control_points):
        assert all(BOXES[i].contains(p, tol=1e-6) for p in P)
    vel = res.velocity_limited
    assert np.allclose(vel.q[0], Q_START, atol=1e-6) and np.allclose(vel.q[-1], Q_GOAL, atol=1e-6)
    assert np.allclose(vel.qd[0], 0.0, atol=1e-6) and np.allclose(vel.qd[-1], 0.0, atol=1e-6)
    assert res.velocity_ratio <= 1 + 1e-6
    assert res.velocity_limited_duration == pytest.approx(29 / 6, abs=1e-4)  # 4.8333 s
    assert res.relaxation_cost <= res.cost + 1e-6
    # the velocity-limited trajectory breaks the acceleration limit; TOPP repairs it
    assert res.acceleration_violation_ratio > 1.5
    assert res.topp_status == "solved"
    assert res.topp_duration >= res.velocity_limited_duration
    assert res.limits_ok
    assert res.topp_acceleration_ratio <= 1.01 and res.topp_velocity_ratio <= 1.01
    ret = res.retimed
    assert np.allclose(ret.q[0], Q_START, atol=1e-6) and np.allclose(ret.q[-1], Q_GOAL, atol=1e-4)
    assert res.gcs_wall_s >= res.gcs_solver_s > 0 and res.topp_wall_s > 0

    # with loose acceleration limits TOPP is *faster*: the control-point velocity bound of the
    # Bézier formulation is conservative along the same path
    loose = solve_gcs_trajopt(BOXES, Q_START, Q_GOAL, v_max=1.0, a_max=100.0)
    assert loose.topp_duration < loose.velocity_limited_duration


@pytest.mark.drake
def test_gcs_trajopt_errors_and_timeout():
    pytest.importorskip("pydrake")
    from gcswalk.baselines.gcs_trajopt import solve_gcs_trajopt

    with pytest.raises(InfeasibleQueryError, match="no region"):
        solve_gcs_trajopt(BOXES, [9.0, 9.0], Q_GOAL, v_max=1.0, a_max=1.0)
    with pytest.raises(InfeasibleQueryError, match="outside region"):
        solve_gcs_trajopt(BOXES, Q_START, Q_GOAL, v_max=1.0, a_max=1.0, start_region=2)
    with pytest.raises(GCSModelError, match="v_max"):
        solve_gcs_trajopt(BOXES, Q_START, Q_GOAL, v_max=[1.0, 2.0, 3.0], a_max=1.0)
    res = solve_gcs_trajopt(BOXES, Q_START, Q_GOAL, v_max=1.0, a_max=1.0, time_limit=1e-4)
    assert res.status == "timeout" and res.gcs_wall_s < 5.0
    # goal region not reachable: two disjoint boxes
    far = [Box([0.0, 0.0], [1.0, 1.0]), Box([5.0, 5.0], [6.0, 6.0])]
    res = solve_gcs_trajopt(far, [0.5, 0.5], [5.5, 5.5], v_max=1.0, a_max=1.0, topp=False)
    assert res.status == "infeasible"


@pytest.mark.drake
def test_iiwa_shelf_to_bin_end_to_end():
    pytest.importorskip("pydrake")
    pytest.importorskip("toppra")
    from gcswalk.baselines.gcs_trajopt import solve_gcs_trajopt
    from gcswalk.motion import load_regions_yaml

    regions = load_regions_yaml()
    q_s = regions["LS_T"].chebyshev_center()[0]
    q_t = regions["RB"].chebyshev_center()[0]
    res = solve_gcs_trajopt(regions, q_s, q_t, v_max=V_IIWA, a_max=A_IIWA,
                            start_region="LS_T", goal_region="RB", time_limit=60)
    assert res.status == "solved", res.message
    assert res.region_names[0] == "LS_T" and res.region_names[-1] == "RB"
    names = list(regions)
    for i, P in zip(res.region_sequence, res.control_points):
        assert all(regions[names[i]].contains(p, tol=1e-5) for p in P)
    # paper Fig. 6 (a different query, top-left shelf to right bin): 2.21 s, 2.57 s after TOPP
    assert 1.5 < res.velocity_limited_duration < 3.5
    assert res.acceleration_violation_ratio > 1.0
    assert res.topp_status == "solved" and res.limits_ok
    assert res.topp_duration > res.velocity_limited_duration
    assert res.gcs_wall_s < 60


def test_missing_toppra_gives_an_install_hint(monkeypatch):
    from gcswalk.baselines.gcs_trajopt import retime_bezier_path
    from gcswalk.baselines.layered_spp import BaselineDependencyError

    monkeypatch.setitem(sys.modules, "toppra", None)
    with pytest.raises(BaselineDependencyError, match=r"pip install gcswalk\[baselines\]"):
        retime_bezier_path([np.zeros((2, 1))], 1.0, 1.0)
