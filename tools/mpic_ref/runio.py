"""Files of the commands: a run's trajectory.csv, target.csv, summary.json (the contract of
plots.py), and the probe's IN.csv (states) and OUT.csv (torques)."""
from __future__ import annotations

import csv
import json
import math
import os
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from . import metrics
from .scenarios import Scenario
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


# ---------------------------------------------------------------------------------- probe
class ProbeInputError(Exception):
    """Bad probe input: the message is for the user (exit 2)."""


def force_axes(point) -> tuple[str, ...]:
    """Column suffixes of a point's force: x, y (and phi if l = 3), also for polar points."""
    return ("x", "y", "phi")[: point.dim]


def probe_columns(sc: Scenario) -> list[str]:
    n = sc.arm.n
    cols = [f"q{i}" for i in range(1, n + 1)] + [f"qd{i}" for i in range(1, n + 1)]
    cols += [f"fe_{a}" for a in force_axes(sc.end_effector.point)]
    for j, vp in enumerate(sc.virtual_points, start=1):
        cols += [f"fv{j}_{a}" for a in force_axes(vp.point)]
    return cols


def read_probe_states(path: Path, sc: Scenario) -> np.ndarray:
    """(rows, columns in probe_columns order) from IN.csv; ProbeInputError on any problem."""
    want = probe_columns(sc)
    try:
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise ProbeInputError(f"cannot read {path}: {exc}") from None
    if not rows:
        raise ProbeInputError(f"{path} is empty: it needs a header row ({','.join(want)})")
    header = [h.strip() for h in rows[0]]
    missing = [c for c in want if c not in header]
    extra = [h for h in header if h not in want]
    dup = sorted({h for h in header if header.count(h) > 1})
    if missing or extra or dup:
        parts = ([f"missing column(s) {', '.join(missing)}"] if missing else []) + \
                ([f"unexpected column(s) {', '.join(extra)}"] if extra else []) + \
                ([f"duplicate column(s) {', '.join(dup)}"] if dup else [])
        raise ProbeInputError(f"{path}: {'; '.join(parts)}; scenario {sc.name} takes the "
                              f"{len(want)} columns {','.join(want)}")
    order = [header.index(c) for c in want]
    data = []
    for line, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue  # blank line
        if len(row) != len(header):
            raise ProbeInputError(f"{path}, line {line}: {len(row)} values, the header has "
                                  f"{len(header)} columns")
        vals = []
        for i in order:
            text = row[i].strip()
            try:
                v = float(text)
            except ValueError:
                raise ProbeInputError(f"{path}, line {line}, column {header[i]}: not a number: "
                                      f"{row[i]!r}") from None
            if not math.isfinite(v):
                raise ProbeInputError(f"{path}, line {line}, column {header[i]}: not finite: "
                                      f"{row[i]!r}")
            vals.append(v)
        data.append(vals)
    if not data:
        raise ProbeInputError(f"{path}: no data rows after the header")
    return np.array(data, float)


def write_csv_atomic(path: Path, header: list[str], rows) -> None:
    """Write a CSV via a temporary file in the same directory and rename it into place."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(header)
            for r in rows:
                w.writerow([repr(float(x)) for x in r])
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
