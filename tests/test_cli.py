import json
import subprocess
import sys

import pytest

from gcswalk.cli import DEMOS, main


def test_demo_list(capsys):
    assert main(["demo", "--list"]) == 0
    out = capsys.readouterr().out
    for name in DEMOS:
        assert name in out


def test_example1_json_keys_and_values(capsys, tmp_path):
    png = tmp_path / "ex1.png"
    assert main(["demo", "example1", "--json", "--plot", str(png)]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("problem", "graph", "status", "walk", "cost", "lower_bound",
                "lower_bound_certified", "verified", "timings", "num_solves"):
        assert key in out
    assert out["walk"] == list("saaabcbt")
    assert out["cost"] == pytest.approx(28.508, abs=1e-3)
    assert out["verified"] is True
    assert out["lower_bound"] == pytest.approx(28.068, abs=1e-3)
    assert out["graph"] == {"vertices": 5, "edges": 8}
    assert {"wall_s", "solver_s", "synthesis_s"} <= set(out["timings"])
    assert png.stat().st_size > 10_000


def test_human_summary(capsys):
    assert main(["demo", "example1"]) == 0
    out = capsys.readouterr().out
    assert "s -> a -> a -> a -> b -> c -> b -> t" in out and "lower bound" in out


def test_bad_input_prints_message_and_exits_2():
    proc = subprocess.run([sys.executable, "-m", "gcswalk", "demo", "no-such-demo"],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert "unknown demo 'no-such-demo'" in proc.stderr
    assert "Traceback" not in proc.stderr
    proc = subprocess.run([sys.executable, "-m", "gcswalk", "demo", "example1", "--seed", "3"],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and "does not take --seed" in proc.stderr
