"""The firmware controller's configuration as one plain record, built once from a scenario.

Config and PointConfig have the fields of the C++ mpic::control::Config / PointConfig, which
the C ABI's mpic_ctl_config (host/ctl_abi/mpic_ctl.h) and the LCM message controller_config_t
(lcmtypes/) repeat under the same names, padded to the compile-time maxima: arrays of
MAX_JOINTS, MAX_VIRTUAL points and MAX_TASK weights, unused entries zero. The enums are the
header's integer codes. firmware.encode() writes a record into the ctypes struct;
hil.config_message() into the LCM message (plus the loop settings only the LCM message has).

    cfg = ctl_config.from_scenario(scenarios.get("fig7"), 1000.0)

The record is what the reference Controller is configured with (controller.Controller.__init__):
the same targets, and a point without a trajectory holds its pose at q0.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import controller as ctl
from . import tasks

# The compile-time maxima of the C ABI and of the LCM message.
MAX_JOINTS = 6
MAX_VIRTUAL = 2
POSE_DIM = 3
MAX_TASK = POSE_DIM * (MAX_VIRTUAL + 1)

# Integer codes of the enums (mpic::control::Law, Coords, TrajectoryKind).
LAWS = {ctl.CONVENTIONAL: 0, ctl.FIRST: 1, ctl.SECOND: 2}
COORDS = {tasks.CARTESIAN: 0, tasks.POLAR: 1}
TRAJ_HOLD = 0
TRAJ_POLAR_QUINTIC = 1

Vector = tuple[float, ...]
Matrix3 = tuple[Vector, Vector, Vector]


def _zeros(n: int) -> Vector:
    return (0.0,) * n


def _zeros33() -> Matrix3:
    return (_zeros(3), _zeros(3), _zeros(3))


@dataclass(frozen=True)
class PointConfig:
    """One target point: link and distance, task coordinates, impedance, trajectory."""
    link: int = 0  # k, 1..N (0: an unused point)
    s_m: float = 0.0
    dim: int = 0
    coords: int = 0  # COORDS
    center_m: Vector = (0.0, 0.0)
    M: Matrix3 = field(default_factory=_zeros33)  # top-left dim x dim used, the rest 0
    B: Matrix3 = field(default_factory=_zeros33)
    K: Matrix3 = field(default_factory=_zeros33)
    trajectory: int = TRAJ_HOLD
    hold_X: Vector = (0.0, 0.0, 0.0)
    quintic_r_m: float = 0.0
    quintic_tf_s: float = 0.0
    quintic_phi0_rad: float = 0.0


@dataclass(frozen=True)
class Config:
    """The whole controller configuration (arm model, law, targets, weight, limits)."""
    num_joints: int
    length_m: Vector
    com_m: Vector
    mass_kg: Vector
    inertia_kgm2: Vector
    friction_Nms: Vector
    gravity_mps2: float
    law: int  # LAWS
    rate_hz: float
    d_Nms: float
    num_virtual: int
    end_effector: PointConfig
    virtual_points: tuple[PointConfig, ...]  # MAX_VIRTUAL, the unused ones PointConfig()
    W_diag: Vector  # MAX_TASK, rows [v1; v2; e]; all 0 = identity
    tau_max_Nm: Vector  # MAX_JOINTS, 0 = no limit
    slew_max_Nm_per_s: Vector


def _padded(values, n: int) -> Vector:
    v = tuple(float(x) for x in values)
    return v + _zeros(n - len(v))


def point_config(arm, q0: np.ndarray, pt: ctl.PointTarget) -> PointConfig:
    p = pt.point
    mats = {}
    for name in ("M", "B", "K"):
        A = np.asarray(getattr(pt.impedance, name), float)
        if A.shape != (p.dim, p.dim):
            raise ValueError(f"impedance {name} must be {p.dim}x{p.dim}, got {A.shape}")
        mats[name] = tuple(tuple(float(A[i, j]) if i < p.dim and j < p.dim else 0.0
                                 for j in range(3)) for i in range(3))
    traj = pt.trajectory
    extra = {}
    if traj is None or isinstance(traj, tasks.Hold):
        # Controller.__init__: a point without a trajectory holds its pose at q0.
        X = (p.evaluate(arm, q0, np.zeros(arm.n))[0] if traj is None
             else np.asarray(traj.X0, float))
        extra = {"trajectory": TRAJ_HOLD, "hold_X": _padded((X[i] for i in range(p.dim)), 3)}
    elif isinstance(traj, tasks.PolarQuintic):
        extra = {"trajectory": TRAJ_POLAR_QUINTIC, "quintic_r_m": float(traj.r_m),
                 "quintic_tf_s": float(traj.tf_s), "quintic_phi0_rad": float(traj.phi0_rad)}
    else:
        raise ValueError(f"trajectory {type(traj).__name__} has no firmware counterpart "
                         "(hold or PolarQuintic)")
    return PointConfig(link=p.link, s_m=float(p.s_m), dim=p.dim, coords=COORDS[p.coords],
                       center_m=tuple(float(c) for c in p.center_m), **mats, **extra)


def from_scenario(sc, rate_hz: float, cfg: ctl.ControllerConfig | None = None,
                  tau_max_Nm=None, slew_max_Nm_per_s=None) -> Config:
    """The configuration of a scenario (cfg: its controller_config(rate_hz) unless given),
    with per-joint torque and slew-rate limits (a scalar or N values; None = the scenario's,
    and no limit if it has none)."""
    cfg = sc.controller_config(rate_hz) if cfg is None else cfg
    tau_max_Nm = sc.tau_max_Nm if tau_max_Nm is None else tau_max_Nm
    slew_max_Nm_per_s = sc.slew_max_Nm_per_s if slew_max_Nm_per_s is None else slew_max_Nm_per_s
    if not cfg.discrete:
        raise ValueError("the firmware controller realises the discrete-time law only")
    arm = sc.arm
    n, nv = arm.n, len(cfg.virtual_points)
    if not 2 <= n <= MAX_JOINTS or nv > MAX_VIRTUAL:
        raise ValueError(f"{n} joints / {nv} virtual end-points exceed the ABI's "
                         f"{MAX_JOINTS} / {MAX_VIRTUAL}")
    if cfg.law not in LAWS:
        raise ValueError(f"unknown law {cfg.law!r}")
    q0 = np.asarray(sc.q0, float)
    W_diag = _zeros(MAX_TASK)
    if cfg.W is not None:
        W = np.asarray(cfg.W, float)
        if W.ndim != 2 or W.shape[0] != W.shape[1] or np.any(W != np.diag(np.diag(W))):
            raise ValueError("the firmware takes a diagonal W only")
        if W.shape[0] > MAX_TASK:
            raise ValueError(f"W is {W.shape[0]}x{W.shape[0]}, more than {MAX_TASK} task rows")
        W_diag = _padded(np.diag(W), MAX_TASK)  # J_c row order [v1; v2; e], as the reference's W
    limits = {}
    for name, vals in (("tau_max_Nm", tau_max_Nm), ("slew_max_Nm_per_s", slew_max_Nm_per_s)):
        vals = _zeros(n) if vals is None else np.broadcast_to(np.asarray(vals, float), (n,))
        limits[name] = _padded(vals, MAX_JOINTS)
    vps = tuple(point_config(arm, q0, vp) for vp in cfg.virtual_points)
    return Config(
        num_joints=n,
        length_m=_padded((l.length_m for l in arm.links), MAX_JOINTS),
        com_m=_padded((l.com_m for l in arm.links), MAX_JOINTS),
        mass_kg=_padded((l.mass_kg for l in arm.links), MAX_JOINTS),
        inertia_kgm2=_padded((l.inertia_kgm2 for l in arm.links), MAX_JOINTS),
        friction_Nms=_padded((arm.friction_Nms[k] for k in range(n)), MAX_JOINTS),
        gravity_mps2=float(arm.gravity_mps2), law=LAWS[cfg.law], rate_hz=float(cfg.rate_hz),
        d_Nms=float(cfg.d_Nms), num_virtual=nv, end_effector=point_config(arm, q0, cfg.end_effector),
        virtual_points=vps + (PointConfig(),) * (MAX_VIRTUAL - nv), W_diag=W_diag, **limits)
