"""`./tools/mpic sim` of the reference engine: the files it writes, and its errors on bad input."""
from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mpic_ref import cli

REPO = Path(__file__).resolve().parents[2]


def _mpic(*args, cwd=REPO):
    env = dict(os.environ, PYTHONPATH=str(REPO / "tools"))
    return subprocess.run([sys.executable, "-m", "mpic_ref.cli", *args], cwd=cwd, env=env,
                          capture_output=True, text=True)


def test_sim_writes_trajectory_summary_targets(tmp_path):
    out = tmp_path / "fig7"
    assert cli.main(["sim", "--scenario", "fig7", "--engine", "reference", "--out", str(out),
                     "--duration", "0.05", "--no-plots", "--jobs", "1"]) == 0
    with open(out / "trajectory.csv") as f:
        rows = list(csv.reader(f))
    n = 6
    header = (["t"] + [f"q{i}" for i in range(1, n + 1)] + [f"qd{i}" for i in range(1, n + 1)]
              + [f"tau{i}" for i in range(1, n + 1)] + ["xe_x", "xe_y", "xe_phi", "xv1_x", "xv1_y", "xv1_phi"])
    assert rows[0] == header
    data = np.array(rows[1:], float)
    assert data.shape == (51, len(header))  # one row per control period, both ends included
    assert np.allclose(np.diff(data[:, 0]), 1e-3)
    s = json.loads((out / "summary.json").read_text())
    assert s["scenario"] == "fig7" and s["law"] == "second" and s["rate_hz"] == 1000.0
    assert np.allclose(s["q0"], data[0, 1:7])
    assert {e["point"] for e in s["axis_errors"]} == {"xe", "xv1"}
    assert s["passed"] is True
    with open(out / "target.csv") as f:
        tgt_header = next(csv.reader(f))
    assert tgt_header[:3] == ["t", "dxe_x", "tgt_xe_x"]


def test_sim_circle_summary_has_center_and_polar_axes(tmp_path):
    out = tmp_path / "fig12"
    assert cli.main(["sim", "--scenario", "fig12", "--out", str(out), "--duration", "0.02",
                     "--no-plots", "--jobs", "1"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["center"] == [0.35, 0.45]
    assert s["points"][0]["axes"] == ["phi", "r"] and s["points"][1]["axes"] == ["x", "y"]
    # the free x axis of joint 3 has no target
    assert s["points"][1]["impedance"]["M"][0] == [0.0, 0.0]


@pytest.mark.parametrize("args,msg", [
    (["sim", "--scenario", "fig99", "--out", "x"], "invalid choice"),
    (["sim", "--scenario", "fig7", "--out", "x", "--rate", "-5"], "must be > 0"),
    (["sim", "--scenario", "fig7", "--out", "x", "--rate", "fast"], "not a number"),
    (["sim", "--scenario", "fig7"], "--out"),
])
def test_bad_arguments_give_a_clear_error(args, msg, tmp_path):
    r = _mpic(*args, cwd=tmp_path)
    assert r.returncode == 2 and msg in r.stderr, r.stderr
    assert not (tmp_path / "x").exists()


def test_unknown_engine_is_refused(tmp_path):
    r = _mpic("sim", "--scenario", "fig7", "--engine", "hardware", "--out", str(tmp_path / "x"))
    assert r.returncode == 2 and "invalid choice" in r.stderr and "hil" in r.stderr
    assert not (tmp_path / "x").exists()
