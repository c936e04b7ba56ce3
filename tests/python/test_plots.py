"""Tests of mpic_ref.plots on small synthetic run directories (no simulator needed)."""
from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")  # plotting is optional; the simulator needs only numpy
from mpic_ref import plots  # noqa: E402

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
LINK_M = 0.4  # Table I link length [m]
ROWS = 50
DT_S = 0.02  # 50 rows -> ~1 s run
SETTLE_S = 0.2  # decay time of the synthetic responses [s]
WOBBLE_HZ = 2.0  # oscillation of the synthetic responses


def _write_csv(path: Path, columns: dict[str, np.ndarray]) -> None:
    names = list(columns)
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(names)
        for row in np.column_stack([columns[n] for n in names]):
            w.writerow(["nan" if np.isnan(v) else repr(float(v)) for v in row])


def _point(q: np.ndarray, link: int, s: float) -> np.ndarray:
    """World (x, y, phi) rows of the point at s [m] along link `link` (1-based)."""
    phi = np.cumsum(q, axis=1)
    x = LINK_M * np.cos(phi[:, : link - 1]).sum(axis=1) + s * np.cos(phi[:, link - 1])
    y = LINK_M * np.sin(phi[:, : link - 1]).sum(axis=1) + s * np.sin(phi[:, link - 1])
    return np.column_stack([x, y, phi[:, link - 1]])


def _response(t: np.ndarray, amp: float) -> np.ndarray:
    return amp * np.exp(-t / SETTLE_S) * np.sin(2 * np.pi * WOBBLE_HZ * t)


def _write_run(run: Path, q: np.ndarray, t: np.ndarray, points: list[dict],
               center: list[float] | None = None) -> None:
    n = q.shape[1]
    traj = {"t": t}
    traj.update({f"q{k + 1}": q[:, k] for k in range(n)})
    qd = np.gradient(q, t, axis=0)
    traj.update({f"qd{k + 1}": qd[:, k] for k in range(n)})
    traj.update({f"tau{k + 1}": np.zeros_like(t) for k in range(n)})
    for p in points:
        xyz = _point(q, p["link"], p["s_m"])
        traj.update({f"{p['name']}_{a}": xyz[:, i] for i, a in enumerate(("x", "y", "phi"))})
    _write_csv(run / "trajectory.csv", traj)

    target = {"t": t}
    for i, p in enumerate(points):
        for j, a in enumerate(p["axes"]):
            amp = 0.01 * (i + j + 1)
            target[f"d{p['name']}_{a}"] = _response(t, amp) * 1.05
            target[f"tgt_{p['name']}_{a}"] = _response(t, amp)
    _write_csv(run / "target.csv", target)


def _summary(run: Path, scenario: str, law: str, n: int, q0, points, **extra) -> None:
    data = {"scenario": scenario, "law": law, "title": f"synthetic {scenario}",
            "num_joints": n, "link_lengths_m": [LINK_M] * n, "q0": list(map(float, q0)),
            "points": points, "duration_s": (ROWS - 1) * DT_S, **extra}
    (run / "summary.json").write_text(json.dumps(data))


@pytest.fixture
def cartesian_run(tmp_path: Path) -> Path:
    """N=3, one virtual end-point, the end-effector's phi target all NaN."""
    t = np.arange(ROWS) * DT_S
    q0 = np.array([0.3, 0.9, 0.8])
    q = q0 + np.column_stack([_response(t, 0.2), _response(t, -0.3), _response(t, 0.4)])
    points = [
        {"name": "xe", "label": "end-effector", "link": 3, "s_m": LINK_M,
         "coords": "cartesian", "axes": ["x", "y", "phi"]},
        {"name": "xv1", "label": "virtual end-point (middle of link 2)", "link": 2,
         "s_m": LINK_M / 2, "coords": "cartesian", "axes": ["x", "y", "phi"]},
    ]
    _write_run(tmp_path, q, t, points)
    # Overwrite one target column with NaN: an axis without a target response.
    rows = list(csv.reader((tmp_path / "target.csv").open()))
    col = rows[0].index("tgt_xe_phi")
    for r in rows[1:]:
        r[col] = "nan"
    with (tmp_path / "target.csv").open("w", newline="") as f:
        csv.writer(f).writerows(rows)
    _summary(tmp_path, "fig7", "second", 3, q0, points)
    return tmp_path


@pytest.fixture
def polar_run(tmp_path: Path) -> Path:
    """N=3 following a circle: polar end-effector, (x, y) virtual end-point on joint 3."""
    t = np.arange(ROWS) * DT_S
    center, radius = np.array([0.5, 0.4]), 0.25
    ang = np.pi * t / t[-1]  # half a turn
    tip = center + radius * np.column_stack([np.cos(ang), np.sin(ang)])
    phi3 = np.full_like(t, np.pi / 2)  # absolute angle of link 3 held fixed
    wrist = tip - LINK_M * np.column_stack([np.cos(phi3), np.sin(phi3)])
    d = np.hypot(wrist[:, 0], wrist[:, 1])
    q2 = np.arccos(d**2 / (2 * LINK_M**2) - 1.0)  # elbow-up two-link inverse kinematics
    q1 = np.arctan2(wrist[:, 1], wrist[:, 0]) - q2 / 2
    q = np.column_stack([q1, q2, phi3 - q1 - q2])
    points = [
        {"name": "xe", "label": "end-effector", "link": 3, "s_m": LINK_M,
         "coords": "polar", "axes": ["phi", "r"]},
        {"name": "xv1", "label": "virtual end-point (joint 3)", "link": 3, "s_m": 0.0,
         "coords": "cartesian", "axes": ["x", "y"]},
    ]
    _write_run(tmp_path, q, t, points)
    _summary(tmp_path, "fig12", "second", 3, q[0], points, center=center.tolist())
    return tmp_path


def _assert_pngs(paths: list[Path], run: Path) -> None:
    assert {p.name for p in paths} == {"stick.png", "displacements.png"}
    for p in paths:
        assert p.parent == run and p.is_file()
        data = p.read_bytes()
        assert len(data) > len(PNG_SIGNATURE)
        assert data[: len(PNG_SIGNATURE)] == PNG_SIGNATURE


def test_cartesian_run_with_nan_target(cartesian_run: Path) -> None:
    _assert_pngs(plots.plot_run(cartesian_run), cartesian_run)


def test_polar_run_with_center(polar_run: Path) -> None:
    _assert_pngs(plots.plot_run(str(polar_run)), polar_run)


def test_run_without_virtual_end_point(cartesian_run: Path) -> None:
    summary = json.loads((cartesian_run / "summary.json").read_text())
    summary["points"] = summary["points"][:1]
    summary["law"] = "conventional"
    (cartesian_run / "summary.json").write_text(json.dumps(summary))
    for name in ("trajectory.csv", "target.csv"):
        rows = list(csv.reader((cartesian_run / name).open()))
        keep = [i for i, h in enumerate(rows[0]) if "xv1" not in h]
        with (cartesian_run / name).open("w", newline="") as f:
            csv.writer(f).writerows([[r[i] for i in keep] for r in rows])
    _assert_pngs(plots.plot_run(cartesian_run), cartesian_run)


def test_joint_positions_tip_matches_forward_kinematics() -> None:
    q = np.array([[0.3, 0.9, 0.8], [0.0, 0.0, 0.0]])
    x, y = plots.joint_positions(q, np.full(3, LINK_M))
    tip = _point(q, 3, LINK_M)
    assert x.shape == (2, 4) and x[0, 0] == 0.0 and y[0, 0] == 0.0
    np.testing.assert_allclose(np.column_stack([x[:, -1], y[:, -1]]), tip[:, :2], atol=1e-12)


def test_missing_trajectory_raises(cartesian_run: Path) -> None:
    missing = cartesian_run / "trajectory.csv"
    missing.unlink()
    with pytest.raises(FileNotFoundError, match=re.escape(str(missing))):
        plots.plot_run(cartesian_run)
