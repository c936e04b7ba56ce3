"""Task points (end-effector, virtual end-points), task coordinates, target impedances, trajectories.

A task point is a point on link k at distance s from joint k (Sec. II-B: the end-point of a
virtual arm).  Its task coordinates are

  * cartesian, l = 3: X = (x [m], y [m], phi [rad]) in the world frame,
  * cartesian, l = 2: X = (x [m], y [m]),
  * polar,     l = 2: X = (phi [rad], r [m]) about a centre c (Fig. 10):
        phi = atan2(y - c_y, x - c_x),  r = |p - c|.

For each task point evaluate() returns X, the analytic Jacobian J = dX/dq and Jdot qd.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .arm import Arm

CARTESIAN = "cartesian"
POLAR = "polar"
AXES = {(CARTESIAN, 3): ("x", "y", "phi"), (CARTESIAN, 2): ("x", "y"), (POLAR, 2): ("phi", "r")}
# Angular task axes: deviations on them are wrapped to (-pi, pi].
ANGULAR_AXES = ("phi",)


def wrap_angle(a):
    """Wrap an angle [rad] (array) to (-pi, pi]."""
    return -((-np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi)


@dataclass(frozen=True)
class TaskPoint:
    link: int  # k, 1-based
    s_m: float  # distance from joint k along link k [m]
    dim: int = 3  # l, task dimension (2 or 3)
    coords: str = CARTESIAN
    center_m: tuple[float, float] = (0.0, 0.0)  # polar origin, world frame [m]

    def __post_init__(self) -> None:
        if (self.coords, self.dim) not in AXES:
            raise ValueError(f"unsupported task coordinates {self.coords!r} with l = {self.dim}")

    @property
    def axes(self) -> tuple[str, ...]:
        return AXES[(self.coords, self.dim)]

    def angular_mask(self) -> np.ndarray:
        return np.array([a in ANGULAR_AXES for a in self.axes])

    def evaluate(self, arm: Arm, q: np.ndarray, qd: np.ndarray):
        """(X, J, Jdot qd) in this point's task coordinates; J is (l, N)."""
        Xw, Jw, aw = arm.point_kinematics(q, qd, self.link, self.s_m)
        if self.coords == CARTESIAN:
            return Xw[: self.dim], Jw[: self.dim], aw[: self.dim]
        return polar_map(Xw[:2], Jw[:2], aw[:2], np.asarray(qd, dtype=float), np.asarray(self.center_m))


def polar_map(p, Jp, ap, qd, c):
    """Polar coordinates (phi, r) of a point p about centre c, with Jacobian and Jdot qd.

    With u = (p - c)/r and u_perp = (-u_y, u_x):
        rdot = u . pdot,                  phidot = u_perp . pdot / r,
        rddot = u . pddot + r phidot^2,   phiddot = (u_perp . pddot - 2 rdot phidot) / r.
    Jdot qd follows by putting pddot = Jdot_p qd (qdd = 0) into these.
    """
    d = p - c
    r = float(np.hypot(d[0], d[1]))
    if r < 1e-9:
        raise ValueError("polar coordinates are undefined at the centre")
    u = d / r
    u_perp = np.array([-u[1], u[0]])
    J = np.vstack([u_perp @ Jp / r, u @ Jp])
    pdot = Jp @ qd
    rdot = u @ pdot
    phidot = u_perp @ pdot / r
    a = np.array([(u_perp @ ap - 2.0 * rdot * phidot) / r, u @ ap + r * phidot**2])
    return np.array([np.arctan2(d[1], d[0]), r]), J, a


@dataclass(frozen=True)
class Impedance:
    """Target impedance M dXdd + B dXd + K dX = F (6), (7); (l, l) symmetric PSD matrices."""

    M: np.ndarray  # inertia [kg | kg m^2]
    B: np.ndarray  # viscosity [N/(m/s) | Nm/(rad/s)]
    K: np.ndarray  # stiffness [N/m | Nm/rad]

    @staticmethod
    def diag(m, b, k) -> "Impedance":
        return Impedance(np.diag(np.asarray(m, float)), np.diag(np.asarray(b, float)),
                         np.diag(np.asarray(k, float)))

    def validate(self, dim: int, need_invertible: bool = False) -> None:
        for name, A in (("M", self.M), ("B", self.B), ("K", self.K)):
            A = np.asarray(A)
            if A.shape != (dim, dim):
                raise ValueError(f"{name} must be {dim}x{dim}, got {A.shape}")
            if not np.all(np.isfinite(A)):
                raise ValueError(f"{name} has non-finite entries")
            if not np.allclose(A, A.T, rtol=0, atol=1e-12 * max(1.0, np.abs(A).max())):
                raise ValueError(f"{name} is not symmetric")
            ev = np.linalg.eigvalsh(A)
            if ev.min() < -1e-12 * max(1.0, np.abs(ev).max()):
                raise ValueError(f"{name} is not positive semi-definite")
            if need_invertible and ev.min() <= 0:
                raise ValueError(f"{name} must be positive definite for this law")

    def discrete(self, dt_s: float) -> np.ndarray:
        """Effective inertia of the period-average target: M + dt/2 B + dt^2/4 K (docs/discrete_time.md)."""
        return self.M + 0.5 * dt_s * self.B + 0.25 * dt_s**2 * self.K


Trajectory = Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class Hold:
    """X^d(t) = X0: desired pose held, zero desired velocity and acceleration."""

    X0: tuple[float, ...]

    def __call__(self, t: float):
        X0 = np.array(self.X0, dtype=float)
        return X0, np.zeros_like(X0), np.zeros_like(X0)


def hold(X0) -> Hold:
    return Hold(tuple(float(x) for x in X0))


@dataclass(frozen=True)
class PolarQuintic:
    """Equation (55): phi_d = 20 pi t^3/tf^3 - 30 pi t^4/tf^4 + 12 pi t^5/tf^5 (a full turn), r_d = r.

    Held at the end point for t > tf.  Returns (X^d, Xdot^d, Xddot^d) in (phi, r).
    """

    r_m: float
    tf_s: float
    phi0_rad: float = 0.0

    def __call__(self, t: float):
        tf = self.tf_s
        tau = min(max(t / tf, 0.0), 1.0)
        phi = np.pi * (20 * tau**3 - 30 * tau**4 + 12 * tau**5)
        if 0.0 < t / tf < 1.0:
            dphi = np.pi * (60 * tau**2 - 120 * tau**3 + 60 * tau**4) / tf
            ddphi = np.pi * (120 * tau - 360 * tau**2 + 240 * tau**3) / tf**2
        else:
            dphi = ddphi = 0.0
        return (np.array([self.phi0_rad + phi, self.r_m]), np.array([dphi, 0.0]), np.array([ddphi, 0.0]))


def deviation(point: TaskPoint, X: np.ndarray, Xd: np.ndarray) -> np.ndarray:
    """dX = X - X^d with angular axes wrapped to (-pi, pi]."""
    dX = np.asarray(X, float) - np.asarray(Xd, float)
    mask = point.angular_mask()
    dX[mask] = wrap_angle(dX[mask])
    return dX
