"""A scenario as a JSON file: the user's own arm, task points, targets, trajectories, forces,
rate, limits and loop settings (docs/scenario_file.md), for every engine and tool:

    ./tools/mpic sim --config my_arm.json --engine reference|firmware|hil --out DIR
    ./tools/mpic probe --config my_arm.json ...      ./tools/mpic check my_arm.json

load(path) gives the scenarios.Scenario (the paper's scenarios are such files too:
scenarios/fig5.json ... fig12.json, written by dump() and checked to load back to the built-in
scenarios field for field). Every problem of a file is a ScenarioFileError naming the field
("end_effector.M: ...").
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from . import controller as ctl
from . import tasks
from .arm import Arm, Link
from .scenarios import Scenario

FORMAT = "mpic-scenario-1"
LAWS = (ctl.CONVENTIONAL, ctl.FIRST, ctl.SECOND)
COORDS = (tasks.CARTESIAN, tasks.POLAR)


class ScenarioFileError(ValueError):
    """A scenario file that cannot be read, with the field it is about."""


def _err(field: str, msg: str) -> ScenarioFileError:
    return ScenarioFileError(f"{field}: {msg}")


def _number(v, field: str, minimum: float | None = None, positive: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise _err(field, f"must be a finite number, got {v!r}")
    x = float(v)
    if positive and not x > 0:
        raise _err(field, f"must be > 0, got {x:g}")
    if minimum is not None and x < minimum:
        raise _err(field, f"must be >= {minimum:g}, got {x:g}")
    return x


def _int(v, field: str, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise _err(field, f"must be an integer in {lo}..{hi}, got {v!r}")
    return v


def _vector(v, field: str, n: int | None = None) -> tuple[float, ...]:
    if not isinstance(v, list):
        raise _err(field, f"must be a list of numbers, got {type(v).__name__}")
    if n is not None and len(v) != n:
        raise _err(field, f"must hold {n} values, got {len(v)}")
    return tuple(_number(x, f"{field}[{i}]") for i, x in enumerate(v))


def _matrix(v, field: str, dim: int) -> np.ndarray:
    """A dim x dim matrix: a list of dim rows, or a list of dim numbers (its diagonal)."""
    if isinstance(v, list) and v and all(not isinstance(x, list) for x in v):
        return np.diag(_vector(v, field, dim))
    if not isinstance(v, list) or len(v) != dim:
        raise _err(field, f"must be {dim} numbers (the diagonal) or {dim} rows of {dim}")
    return np.array([_vector(row, f"{field}[{i}]", dim) for i, row in enumerate(v)])


def _keys(d, field: str, required: set[str], optional: set[str]) -> dict:
    if not isinstance(d, dict):
        raise _err(field, f"must be an object, got {type(d).__name__}")
    missing = required - d.keys()
    if missing:
        raise _err(field, f"missing {', '.join(sorted(missing))}")
    unknown = d.keys() - required - optional
    if unknown:
        raise _err(field, f"unknown field(s) {', '.join(sorted(unknown))} "
                          f"(known: {', '.join(sorted(required | optional))})")
    return d


def _point(d, field: str, n: int, arm: Arm) -> ctl.PointTarget:
    _keys(d, field, {"link", "s_m", "dim", "M", "B", "K"}, {"coords", "center_m", "trajectory"})
    link = _int(d["link"], f"{field}.link", 1, n)
    coords = d.get("coords", tasks.CARTESIAN)
    if coords not in COORDS:
        raise _err(f"{field}.coords", f"must be one of {', '.join(COORDS)}, got {coords!r}")
    dim = _int(d["dim"], f"{field}.dim", 2, 3)
    if coords == tasks.POLAR and dim != 2:
        raise _err(f"{field}.dim", "a polar point has dim 2 (phi, r)")
    s_m = _number(d["s_m"], f"{field}.s_m", minimum=0.0)
    if s_m > arm.links[link - 1].length_m:
        raise _err(f"{field}.s_m", f"{s_m:g} m is beyond link {link} ({arm.links[link - 1].length_m:g} m)")
    center = _vector(d.get("center_m", [0.0, 0.0]), f"{field}.center_m", 2)
    imp = tasks.Impedance(*(_matrix(d[k], f"{field}.{k}", dim) for k in ("M", "B", "K")))
    traj = None
    if "trajectory" in d:
        t = _keys(d["trajectory"], f"{field}.trajectory", {"kind"}, {"r_m", "tf_s", "phi0_rad", "X"})
        kind = t["kind"]
        if kind == "hold":
            if "X" in t:
                traj = tasks.Hold(np.asarray(_vector(t["X"], f"{field}.trajectory.X", dim)))
        elif kind == "polar_quintic":
            if coords != tasks.POLAR:
                raise _err(f"{field}.trajectory", "polar_quintic (55) needs coords polar")
            traj = tasks.PolarQuintic(
                r_m=_number(t.get("r_m"), f"{field}.trajectory.r_m", positive=True),
                tf_s=_number(t.get("tf_s"), f"{field}.trajectory.tf_s", positive=True),
                phi0_rad=_number(t.get("phi0_rad", 0.0), f"{field}.trajectory.phi0_rad"))
        else:
            raise _err(f"{field}.trajectory.kind", f"must be hold or polar_quintic, got {kind!r}")
    point = tasks.TaskPoint(link=link, s_m=s_m, dim=dim, coords=coords, center_m=center)
    return ctl.PointTarget(point, imp, traj)


def from_dict(d: dict, source: str = "<dict>") -> Scenario:
    """The Scenario of a file's contents (module docstring; docs/scenario_file.md)."""
    _keys(d, "file", {"format", "name", "law", "arm", "q0_rad", "end_effector"},
          {"title", "virtual_points", "forces", "d_Nms", "W_diag", "rate_hz", "duration_s",
           "limits", "loop", "center_m"})
    if d["format"] != FORMAT:
        raise _err("format", f"must be {FORMAT!r}, got {d['format']!r}")
    name = d["name"]
    if not isinstance(name, str) or not name or "/" in name:
        raise _err("name", f"must be a non-empty string without '/', got {name!r}")
    law = d["law"]
    if law not in LAWS:
        raise _err("law", f"must be one of {', '.join(LAWS)}, got {law!r}")
    a = _keys(d["arm"], "arm", {"links"}, {"gravity_mps2", "friction_Nms"})
    if not isinstance(a["links"], list) or not 2 <= len(a["links"]) <= 6:
        raise _err("arm.links", "must be a list of 2..6 links")
    links = []
    for k, l in enumerate(a["links"]):
        f = f"arm.links[{k}]"
        _keys(l, f, {"length_m", "mass_kg", "com_m", "inertia_kgm2"}, set())
        links.append(Link(length_m=_number(l["length_m"], f"{f}.length_m", positive=True),
                          mass_kg=_number(l["mass_kg"], f"{f}.mass_kg", positive=True),
                          com_m=_number(l["com_m"], f"{f}.com_m", minimum=0.0),
                          inertia_kgm2=_number(l["inertia_kgm2"], f"{f}.inertia_kgm2", minimum=0.0)))
    n = len(links)
    try:
        arm = Arm(links=tuple(links), gravity_mps2=_number(a.get("gravity_mps2", 0.0), "arm.gravity_mps2", minimum=0.0),
                  friction_Nms=_vector(a.get("friction_Nms", [0.0] * n), "arm.friction_Nms", n))
    except ValueError as exc:
        raise _err("arm", str(exc)) from None
    q0 = _vector(d["q0_rad"], "q0_rad", n)
    ee = _point(d["end_effector"], "end_effector", n, arm)
    vps_in = d.get("virtual_points", [])
    if not isinstance(vps_in, list) or len(vps_in) > 2:
        raise _err("virtual_points", "must be a list of at most 2 points")
    vps = tuple(_point(v, f"virtual_points[{j}]", n, arm) for j, v in enumerate(vps_in))
    forces = _keys(d.get("forces", {}), "forces", set(), {"F_e", "F_v"})
    nfv = sum(v.point.dim for v in vps)
    F_e = _vector(forces.get("F_e", [0.0] * ee.point.dim), "forces.F_e", ee.point.dim)
    F_v = _vector(forces.get("F_v", [0.0] * nfv), "forces.F_v", nfv)
    W = None
    if d.get("W_diag") is not None:
        W = np.diag(_vector(d["W_diag"], "W_diag", ee.point.dim + nfv))
    limits = _keys(d.get("limits", {}), "limits", set(), {"tau_max_Nm", "slew_max_Nm_per_s"})
    loop = _keys(d.get("loop", {}), "loop", set(), {"timeout_periods", "saturation_steps",
                                                    "plausible_accel_radps2", "plausible_angle_tol_rad"})
    accel = (_number(loop["plausible_accel_radps2"], "loop.plausible_accel_radps2", minimum=0.0)
             if "plausible_accel_radps2" in loop else None)
    if accel is not None and accel != 0.0 and not 1.0 <= accel <= 1e7:
        raise _err("loop.plausible_accel_radps2", f"must be 0 (off) or in 1 .. 1e7 rad/s^2, got {accel:g}")
    tol = (_number(loop["plausible_angle_tol_rad"], "loop.plausible_angle_tol_rad", minimum=0.0)
           if "plausible_angle_tol_rad" in loop else None)
    if tol is not None and tol > 1.0:
        raise _err("loop.plausible_angle_tol_rad", f"must be in 0 .. 1 rad, got {tol:g}")
    sc = Scenario(
        name=name, title=str(d.get("title", f"{name} (scenario file {source})")), law=law, arm=arm,
        q0=q0, end_effector=ee, virtual_points=vps, F_e=F_e, F_v=F_v,
        d_Nms=_number(d.get("d_Nms", 10.0), "d_Nms", minimum=0.0),
        center_m=(_vector(d["center_m"], "center_m", 2) if d.get("center_m") is not None else None),
        duration_s=_number(d.get("duration_s", 2.0), "duration_s", positive=True),
        rate_hz=_number(d["rate_hz"], "rate_hz", positive=True) if "rate_hz" in d else None,
        W=W,
        tau_max_Nm=(_vector(limits["tau_max_Nm"], "limits.tau_max_Nm", n) if "tau_max_Nm" in limits else None),
        slew_max_Nm_per_s=(_vector(limits["slew_max_Nm_per_s"], "limits.slew_max_Nm_per_s", n)
                           if "slew_max_Nm_per_s" in limits else None),
        timeout_periods=(_int(loop["timeout_periods"], "loop.timeout_periods", 1, 10000)
                         if "timeout_periods" in loop else None),
        saturation_steps=(_int(loop["saturation_steps"], "loop.saturation_steps", 1, 10000)
                          if "saturation_steps" in loop else None),
        plausible_accel_radps2=accel, plausible_angle_tol_rad=tol)
    try:
        sc.controller_config(sc.rate_hz or 1000.0).validate(arm)
    except ValueError as exc:
        raise _err("targets", str(exc)) from None
    return sc


def load(path: Path | str) -> Scenario:
    """The Scenario of a scenario file."""
    path = Path(path)
    try:
        d = json.loads(path.read_text())
    except OSError as exc:
        raise ScenarioFileError(f"{path}: cannot read it: {exc.strerror}") from None
    except json.JSONDecodeError as exc:
        raise ScenarioFileError(f"{path}: not JSON: {exc}") from None
    try:
        return from_dict(d, str(path))
    except ScenarioFileError as exc:
        raise ScenarioFileError(f"{path}: {exc}") from None


def _m(A) -> list:
    A = np.asarray(A, float)
    return [float(x) for x in np.diag(A)] if np.array_equal(A, np.diag(np.diag(A))) else A.tolist()


def _point_dict(pt: ctl.PointTarget) -> dict:
    p = pt.point
    d = {"link": p.link, "s_m": float(p.s_m), "dim": p.dim, "coords": p.coords,
         "M": _m(pt.impedance.M), "B": _m(pt.impedance.B), "K": _m(pt.impedance.K)}
    if p.coords == tasks.POLAR:
        d["center_m"] = [float(c) for c in p.center_m]
    t = pt.trajectory
    if isinstance(t, tasks.PolarQuintic):
        d["trajectory"] = {"kind": "polar_quintic", "r_m": float(t.r_m), "tf_s": float(t.tf_s),
                           "phi0_rad": float(t.phi0_rad)}
    elif isinstance(t, tasks.Hold):
        d["trajectory"] = {"kind": "hold", "X": [float(x) for x in t.X0]}
    return d


def to_dict(sc: Scenario) -> dict:
    """The file contents of a Scenario (load(dump) gives it back)."""
    d = {"format": FORMAT, "name": sc.name, "title": sc.title, "law": sc.law,
         "arm": {"links": [{"length_m": l.length_m, "mass_kg": l.mass_kg, "com_m": l.com_m,
                            "inertia_kgm2": l.inertia_kgm2} for l in sc.arm.links],
                 "gravity_mps2": sc.arm.gravity_mps2, "friction_Nms": list(sc.arm.friction_Nms)},
         "q0_rad": [float(q) for q in sc.q0],
         "end_effector": _point_dict(sc.end_effector),
         "virtual_points": [_point_dict(v) for v in sc.virtual_points],
         "forces": {"F_e": list(sc.F_e), "F_v": list(sc.F_v)},
         "d_Nms": sc.d_Nms, "duration_s": sc.duration_s}
    if sc.center_m is not None:
        d["center_m"] = list(sc.center_m)
    if sc.W is not None:
        d["W_diag"] = [float(w) for w in np.diag(sc.W)]
    if sc.rate_hz is not None:
        d["rate_hz"] = sc.rate_hz
    limits = {k: list(v) for k, v in (("tau_max_Nm", sc.tau_max_Nm), ("slew_max_Nm_per_s", sc.slew_max_Nm_per_s))
              if v is not None}
    if limits:
        d["limits"] = limits
    loop = {k: v for k, v in (("timeout_periods", sc.timeout_periods), ("saturation_steps", sc.saturation_steps),
                              ("plausible_accel_radps2", sc.plausible_accel_radps2),
                              ("plausible_angle_tol_rad", sc.plausible_angle_tol_rad))
            if v is not None}
    if loop:
        d["loop"] = loop
    return d


def dump(sc: Scenario, path: Path | str) -> None:
    Path(path).write_text(json.dumps(to_dict(sc), indent=2) + "\n")
