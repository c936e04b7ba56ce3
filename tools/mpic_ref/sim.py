"""Float64 closed-loop simulation: plant (5) by RK4 with sub-steps, torque held per control period.

The controller samples q, qd and the external forces at t_k = k / rate and its torque is held
(zero-order hold) over [t_k, t_k+1).  The external forces act on the plant through the Jacobians
of their points at the current configuration (within the sub-steps too).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .arm import Arm
from .controller import Controller
from .scenarios import Scenario
from .tasks import deviation, hold

DEFAULT_RATE_HZ = 1000.0
DEFAULT_SUBSTEPS = 2
# A run whose joint speed exceeds this is declared diverged and stopped [rad/s].
DIVERGED_QD_RADPS = 1e3

ControlFn = Callable[[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray]


@dataclass
class Run:
    scenario: Scenario
    rate_hz: float
    substeps: int
    t: np.ndarray  # (T,) [s]
    q: np.ndarray  # (T, N) [rad]
    qd: np.ndarray  # (T, N) [rad/s]
    tau: np.ndarray  # (T, N) [Nm], held over [t_k, t_k+1)
    xe_world: np.ndarray  # (T, 3) end-effector (x, y, phi) [m, m, rad]
    xv_world: np.ndarray  # (T, n_v, 3) virtual end-points (x, y, phi)
    diverged: bool = False

    def deviations(self) -> dict[str, np.ndarray]:
        """Deviation X - X^d(t) of every target point in its task coordinates, keyed xe, xv1.."""
        sc = self.scenario
        z = np.zeros(sc.arm.n)
        out = {}
        for name, pt in point_targets(sc):
            traj = pt.trajectory or hold(pt.point.evaluate(sc.arm, np.asarray(sc.q0), z)[0])
            d = np.empty((self.t.size, pt.point.dim))
            for i, (ti, qi) in enumerate(zip(self.t, self.q)):
                X = pt.point.evaluate(sc.arm, qi, z)[0]
                d[i] = deviation(pt.point, X, traj(ti)[0])
            out[name] = d
        return out


def point_targets(sc: Scenario):
    """[("xe", end-effector target), ("xv1", ...), ...]."""
    return [("xe", sc.end_effector)] + [(f"xv{j}", vp) for j, vp in enumerate(sc.virtual_points, start=1)]


def external_joint_torque(sc: Scenario, q, F_e, F_v) -> np.ndarray:
    """J_e^T F_e + J_v^T F_v at q (world-frame forces on the physical points)."""
    ee = sc.end_effector.point
    if np.any(F_e) and ee.coords != "cartesian":
        raise ValueError("external end-effector forces are given in world (cartesian) axes")
    pts = [ee] + [vp.point for vp in sc.virtual_points]
    Js = sc.arm.point_jacobians(q, [(p.link, p.s_m) for p in pts])
    ext = Js[0][: len(F_e)].T @ F_e
    i = 0
    for p, J in zip(pts[1:], Js[1:]):
        ext += J[: p.dim].T @ F_v[i:i + p.dim]
        i += p.dim
    return ext


def simulate(sc: Scenario, rate_hz: float = DEFAULT_RATE_HZ, duration_s: float | None = None,
             substeps: int = DEFAULT_SUBSTEPS, control: ControlFn | None = None,
             discrete: bool = True) -> Run:
    """Closed loop of the scenario; control(t, q, qd, F_e, F_v) -> tau defaults to the reference."""
    if not (np.isfinite(rate_hz) and rate_hz > 0):
        raise ValueError(f"rate must be a positive number of Hz, got {rate_hz}")
    if substeps < 1:
        raise ValueError("substeps must be >= 1")
    duration_s = sc.duration_s if duration_s is None else duration_s
    if not (np.isfinite(duration_s) and duration_s > 0):
        raise ValueError("duration must be > 0 s")
    arm = sc.arm
    if control is None:
        control = Controller(arm, sc.controller_config(rate_hz, discrete), np.asarray(sc.q0)).evaluate
    dt = 1.0 / rate_hz
    steps = int(round(duration_s * rate_hz)) + 1
    h = dt / substeps
    F_e, F_v = np.asarray(sc.F_e, float), np.asarray(sc.F_v, float)
    n, nv = arm.n, len(sc.virtual_points)
    t = np.arange(steps) * dt
    Q, QD, TAU = (np.full((steps, n), np.nan) for _ in range(3))
    XE = np.full((steps, 3), np.nan)
    XV = np.full((steps, nv, 3), np.nan)
    q, qd = np.array(sc.q0, float), np.zeros(n)
    diverged = False

    def f(q_, qd_, tau_):
        qdd = arm.forward_dynamics(q_, qd_, tau_ + external_joint_torque(sc, q_, F_e, F_v))
        return qd_, qdd

    for k in range(steps):
        tau = np.asarray(control(t[k], q, qd, F_e, F_v), float)
        Q[k], QD[k], TAU[k] = q, qd, tau
        XE[k] = arm.point_pose(q, sc.end_effector.point.link, sc.end_effector.point.s_m)
        for j, vp in enumerate(sc.virtual_points):
            XV[k, j] = arm.point_pose(q, vp.point.link, vp.point.s_m)
        if not (np.all(np.isfinite(tau)) and np.all(np.abs(qd) < DIVERGED_QD_RADPS)):
            diverged = True
            break
        if k == steps - 1:
            break
        for _ in range(substeps):  # classical RK4, tau held
            k1q, k1v = f(q, qd, tau)
            k2q, k2v = f(q + 0.5 * h * k1q, qd + 0.5 * h * k1v, tau)
            k3q, k3v = f(q + 0.5 * h * k2q, qd + 0.5 * h * k2v, tau)
            k4q, k4v = f(q + h * k3q, qd + h * k3v, tau)
            q = q + h / 6.0 * (k1q + 2 * k2q + 2 * k3q + k4q)
            qd = qd + h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)
    last = k + 1
    return Run(scenario=sc, rate_hz=rate_hz, substeps=substeps, t=t[:last], q=Q[:last], qd=QD[:last],
               tau=TAU[:last], xe_world=XE[:last], xv_world=XV[:last], diverged=diverged)
