"""Planar maze demo: end-to-end synthesis + search + re-timing, Fig. 6-style plot."""

from __future__ import annotations

import json

import numpy as np

from gcswalk.problems.arm_planar import (
    limit_colors,
    maze_graph,
    maze_spec,
    random_query,
    run_demo,
    run_trial,
    search_options,
    synthesize,
)


def test_limit_colors_fig6_code():
    spec = maze_spec()
    qd = np.array([[0.0, 0.0], [1.95, 0.0], [0.0, 0.0], [0.0, 0.0], [1.99, 0.1]])
    qdd = np.array([[0.0, 0.0], [0.0, 0.5], [2.9, 0.0], [0.0, -3.1], [2.95, 0.0]])
    assert limit_colors(spec, qd, qdd) == ["free", "velocity", "acceleration", "violated",
                                           "acceleration"]


def test_demo_end_to_end(tmp_path):
    png = tmp_path / "maze.png"
    out = run_demo(plot=png)
    json.dumps(out)  # JSON-ready
    assert out["problem"] == "arm-planar"
    assert out["graph"] == {"vertices": 8, "edges": 20}
    assert out["status"] == "solved" and out["success"]
    assert out["verified"] and out["limits_ok"]
    assert out["walk"][0] == "A" and out["walk"][-1] == "target"
    # no surrogate and all products: the bound is certified and below the cost
    assert out["lower_bound_certified"]
    assert out["lower_bound"] <= out["cost"] + 1e-6
    assert 3.375 - 1e-9 <= out["duration"] <= 4.5  # 3.375 s is the best fixed walk found
    assert out["limits"]["velocity_ratio"] <= 1 + 1e-6
    assert out["timings"]["wall_s"] > 0 and out["num_solves"] > 0
    assert png.exists() and png.stat().st_size > 10_000


def test_random_queries_with_control_points():
    mg = maze_graph(None, contain_control_points=True)  # goal-conditioned: one synthesis
    ctg = synthesize(mg, products="all")
    opts = search_options(mg)
    for seed in range(3):
        qs, qt = random_query(seed)
        rec = run_trial(mg, ctg, opts, qs, qt)
        assert rec["success"], (seed, rec["status"])
        assert rec["limits"]["control_points_checked"]
        assert rec["limits"]["control_point_violation"] <= 1e-6
        assert rec["limits"]["path_violation"] <= 1e-6
        assert rec["lower_bound_certified"] and rec["lower_bound"] <= rec["cost"] + 1e-6
