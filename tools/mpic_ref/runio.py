"""Writing a run to disk: trajectory.csv, target.csv, summary.json (the contract of plots.py)."""
from __future__ import annotations

import csv
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from . import metrics
from .sim import Run, point_targets

POINT_LABELS = {"xe": "end-effector"}


def window(run: Run, t_end_s: float) -> Run:
    """The part of a run with t <= t_end_s."""
    w = run.t <= t_end_s + 1e-9
    return replace(run, t=run.t[w], q=run.q[w], qd=run.qd[w], tau=run.tau[w],
                   xe_world=run.xe_world[w], xv_world=run.xv_world[w])


def _fmt(x: float) -> str:
    return repr(float(x))


def write_trajectory(run: Run, path: Path) -> None:
    n = run.scenario.arm.n
    nv = len(run.scenario.virtual_points)
    header = (["t"] + [f"q{i}" for i in range(1, n + 1)] + [f"qd{i}" for i in range(1, n + 1)]
              + [f"tau{i}" for i in range(1, n + 1)] + ["xe_x", "xe_y", "xe_phi"]
              + [f"xv{j}_{a}" for j in range(1, nv + 1) for a in ("x", "y", "phi")])
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for k in range(run.t.size):
            row = [run.t[k], *run.q[k], *run.qd[k], *run.tau[k], *run.xe_world[k], *run.xv_world[k].ravel()]
            w.writerow([_fmt(x) for x in row])


def write_targets(run: Run, path: Path, devs, tgts) -> None:
    cols, data = ["t"], [run.t]
    for name, pt in point_targets(run.scenario):
        for i, axis in enumerate(pt.point.axes):
            cols += [f"d{name}_{axis}", f"tgt_{name}_{axis}"]
            data += [devs[name][:, i], tgts[name][:, i]]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for row in np.column_stack(data):
            w.writerow([_fmt(x) for x in row])


def _jsonable(x):
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        return None if not math.isfinite(float(x)) else float(x)
    if isinstance(x, (np.integer, np.bool_)):
        return x.item()
    return x


def _impedance(imp) -> dict:
    return {"M": np.asarray(imp.M), "B": np.asarray(imp.B), "K": np.asarray(imp.K)}


def summary(run: Run, engine: str, errs, crits, extra: dict | None = None) -> dict:
    sc = run.scenario
    points = []
    for name, pt in point_targets(sc):
        p = pt.point
        label = POINT_LABELS.get(name) or (f"virtual end-point {name[2:]} (link {p.link}, s = {p.s_m:g} m)")
        points.append({"name": name, "label": label, "link": p.link, "s_m": p.s_m, "coords": p.coords,
                       "axes": list(p.axes), "impedance": _impedance(pt.impedance),
                       "trajectory": type(pt.trajectory).__name__ if pt.trajectory else "Hold(X(0))"})
    out = {
        "scenario": sc.name, "title": sc.title, "law": sc.law, "engine": engine,
        "rate_hz": run.rate_hz, "substeps": run.substeps, "duration_s": float(run.t[-1]),
        "num_joints": sc.arm.n,
        "links": [{"length_m": l.length_m, "mass_kg": l.mass_kg, "com_m": l.com_m,
                   "inertia_kgm2": l.inertia_kgm2} for l in sc.arm.links],
        "link_lengths_m": [l.length_m for l in sc.arm.links],
        "gravity_mps2": sc.arm.gravity_mps2, "friction_Nms": list(sc.arm.friction_Nms),
        "q0": list(sc.q0), "d_Nms": sc.d_Nms, "F_e": list(sc.F_e), "F_v": list(sc.F_v),
        "points": points, "axis_errors": errs, "criteria": metrics.as_dicts(crits),
        "passed": all(c.passed for c in crits), "diverged": run.diverged,
    }
    if sc.center_m is not None:
        out["center"] = list(sc.center_m)
    if extra:
        out.update(extra)
    return _jsonable(out)


def write_run(run: Run, out_dir: Path, engine: str, crits, extra: dict | None = None,
              plots: bool = True) -> dict:
    """Write the three files (and the plots) of a run into out_dir; returns the summary dict."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    devs = run.deviations()
    tgts = metrics.target_responses(run)
    errs = metrics.axis_errors(run, devs=devs, tgts=tgts)
    write_trajectory(run, out_dir / "trajectory.csv")
    write_targets(run, out_dir / "target.csv", devs, tgts)
    summ = summary(run, engine, errs, crits, extra)
    (out_dir / "summary.json").write_text(json.dumps(summ, indent=2) + "\n")
    if plots:
        from . import plots as plotmod  # matplotlib only when plotting

        plotmod.plot_run(out_dir)
    return summ
