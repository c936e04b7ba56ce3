"""Discrete-time realisation of the three control laws (docs/discrete_time.md).

Every law is computed the same way, from q, qd and the measured external forces only:

1. Each target impedance (6), (7) is replaced by its period-average form for the coming control
   period of length dt (torque, hence acceleration, is held over the period):
       M_t (Xdd - Xdd^d) + B_t (Xd_avg - Xd^d_avg) + K_t (X_avg - X^d_avg) = F
   with Xd_avg = Xd + dt/2 Xdd and X_avg = X + dt/2 Xd + dt^2/4 Xdd (trapezoid over the period),
   i.e. M_eff Xdd = g with M_eff = M_t + dt/2 B_t + dt^2/4 K_t.  dt = 0 gives (6), (7) exactly.
   With Xdd = J qdd + Jdot qd this is the residual r(qdd) = M_eff (J qdd + Jdot qd) - g.
2. The law states which residuals are to vanish, and in what order of priority:
       conventional (41):       end-effector
       first approach (34):     all points at once, with the realised impedance (35)-(37)
                                of the optimal joint impedance (17)-(33)
       second approach (41)-(48): end-effector, then virtual end-points
   A level that cannot vanish is minimised in the norm r^T M_eff^+ r, which is the paper's own
   criterion: its normal equations are (13)/(34) for the first approach and (50) for the
   virtual end-points of the second.  Axes with M_eff = 0 (zero target inertia, viscosity and
   stiffness) carry no target: they are free.
3. Whatever freedom is left -- the internal motion of redundant and singular cases -- follows
   the arm's natural inertia with the law's dissipation ((51) or (52)): among all accelerations
   meeting the levels, qdd* is the closest to the natural acceleration
   qdd_nat = M^-1 (J_e^T F_e + J_v^T F_v + tau_dissip) in the metric M (Gauss's principle).
   This resolves the algebraic loop of the acceleration feedback in (11), (38), (47), (48).
4. tau = M qdd* + h(q, qd) - J_e^T F_e - J_v^T F_v  (the inverse of the motion equation (5)).

The result equals the paper's laws whenever those are well defined: for dt = 0 the torque is a
fixed point of the literal formulas in laws.py (tests/python/test_ref_controller.py).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import laws
from .arm import Arm
from .tasks import Impedance, TaskPoint, Trajectory, deviation, hold

CONVENTIONAL = "conventional"
FIRST = "first"
SECOND = "second"
LAWS = (CONVENTIONAL, FIRST, SECOND)

# Singular values below RANK_RTOL * (largest) are treated as zero when a level is solved.
RANK_RTOL = laws.RANK_RTOL
# Eigenvalues of an effective target inertia below this fraction of its largest are free axes.
FREE_AXIS_RTOL = 1e-12


@dataclass(frozen=True)
class PointTarget:
    """A task point with its target impedance and desired trajectory (None: hold X(0))."""

    point: TaskPoint
    impedance: Impedance
    trajectory: Trajectory | None = None


@dataclass(frozen=True)
class ControllerConfig:
    law: str
    end_effector: PointTarget
    virtual_points: tuple[PointTarget, ...] = ()
    d_Nms: float = 10.0  # dissipation gain d of (51), (52) [Nm/(rad/s)]
    W: np.ndarray | None = None  # weight of (22) for the first approach; None = identity
    rate_hz: float = 1000.0
    discrete: bool = True  # False: the continuous law (dt = 0) with the algebraic loop resolved

    def validate(self, arm: Arm) -> None:
        if self.law not in LAWS:
            raise ValueError(f"law must be one of {LAWS}, got {self.law!r}")
        if not (np.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise ValueError("rate_hz must be finite and > 0")
        if not (np.isfinite(self.d_Nms) and self.d_Nms >= 0):
            raise ValueError("d_Nms must be finite and >= 0")
        for pt in (self.end_effector, *self.virtual_points):
            arm._check_point(pt.point.link, pt.point.s_m)
            pt.impedance.validate(pt.point.dim, need_invertible=(self.law == FIRST))
        if self.W is not None:
            n = sum(p.point.dim for p in (*self.virtual_points, self.end_effector))
            W = np.asarray(self.W)
            if W.shape != (n, n) or not np.all(np.isfinite(W)) or np.any(np.abs(np.diag(W)) == 0) \
                    or np.any(W != np.diag(np.diag(W))):
                raise ValueError(f"W must be a nonsingular diagonal {n}x{n} matrix")


@dataclass
class StepInfo:
    qdd: np.ndarray  # the resolved closed-loop acceleration qdd* [rad/s^2]
    tau_dissip: np.ndarray
    level_ranks: list[int] = field(default_factory=list)


class Controller:
    """The reference controller for one arm and configuration.

    evaluate(t, q, qd, F_e, F_v) -> tau is a pure function of its arguments; the desired
    trajectories of 'hold' targets are fixed from the pose at q0 given to the constructor.
    """

    def __init__(self, arm: Arm, cfg: ControllerConfig, q0: np.ndarray):
        cfg.validate(arm)
        self.arm, self.cfg = arm, cfg
        self.dt = 1.0 / cfg.rate_hz if cfg.discrete else 0.0
        q0 = np.asarray(q0, float)
        z = np.zeros(arm.n)
        self.targets = []
        for pt in (*cfg.virtual_points, cfg.end_effector):  # J_c order: [J_v; J_e]
            traj = pt.trajectory or hold(pt.point.evaluate(arm, q0, z)[0])
            self.targets.append((pt.point, pt.impedance, traj))
        self.n_v = len(cfg.virtual_points)
        dims = [p.dim for p, _, _ in self.targets]
        self.imp_c = Impedance(*(laws.block_diag(*(getattr(imp, a) for _, imp, _ in self.targets))
                                 for a in ("M", "B", "K")))
        self.W = np.eye(sum(dims)) if cfg.W is None else np.asarray(cfg.W, float)
        self._slices = np.cumsum([0] + dims)

    # ------------------------------------------------------------------ pieces
    def task_state(self, t: float, q: np.ndarray, qd: np.ndarray):
        """Concatenated (J_c, Jdot_c qd, Xd_c, dX_avg, dXd_avg, Xdd^d_avg) for all points.

        dX_avg = X - X^d_avg + dt/2 Xd and dXd_avg = Xd - Xd^d_avg hold the parts of the
        period-average deviation that do not depend on the unknown acceleration.
        """
        dt = self.dt
        rows = []
        for point, _, traj in self.targets:
            X, J, a = point.evaluate(self.arm, q, qd)
            Xd0, Vd0, Ad0 = traj(t)
            if dt > 0:
                Xd1, Vd1, Ad1 = traj(t + dt)
                Xd_avg = Xd0 + 0.5 * deviation(point, Xd1, Xd0)
                Vd_avg, Ad_avg = 0.5 * (Vd0 + Vd1), 0.5 * (Ad0 + Ad1)
            else:
                Xd_avg, Vd_avg, Ad_avg = Xd0, Vd0, Ad0
            v = J @ qd
            rows.append((J, a, v, deviation(point, X, Xd_avg) + 0.5 * dt * v, v - Vd_avg, Ad_avg))
        return tuple(np.concatenate(c) if c[0].ndim == 1 else np.vstack(c) for c in zip(*rows))

    def dissipation(self, M: np.ndarray, J_e: np.ndarray, J_v: np.ndarray, qd: np.ndarray):
        d = self.cfg.d_Nms
        if self.cfg.law == CONVENTIONAL or self.n_v == 0:
            return laws.tau_dissip_51(M, J_e, qd, d)
        return laws.tau_dissp_52(M, J_e, J_v, qd, d)

    @staticmethod
    def weighted_rows(M_eff: np.ndarray, J: np.ndarray, Jdq: np.ndarray, g: np.ndarray):
        """Rows (A, b) with |A qdd - b|^2 = r^T M_eff^+ r, r = M_eff (J qdd + Jdq) - g.

        Eigen-directions of M_eff with zero eigenvalue (free axes) give no row.
        """
        w, U = np.linalg.eigh(0.5 * (M_eff + M_eff.T))
        keep = w > FREE_AXIS_RTOL * max(w.max(initial=0.0), np.finfo(float).tiny)
        w, U = w[keep], U[:, keep]
        sq = np.sqrt(w)
        A = (sq[:, None] * U.T) @ J
        b = (U.T @ g) / sq - sq * (U.T @ Jdq)
        return A, b

    def levels(self, M, J_c, Jdq_c, dX, dXd, Add):
        """The law's prioritised list of (A, b) levels."""
        dt, law, n = self.dt, self.cfg.law, self._slices
        imp = self.imp_c

        def target_rows(sl, Mt, Bt, Kt, extra=0.0):
            M_eff = Mt + 0.5 * dt * Bt + 0.25 * dt**2 * Kt
            g = Mt @ Add[sl] - Bt @ dXd[sl] - Kt @ dX[sl] + self._F_c[sl] + extra
            return self.weighted_rows(M_eff, J_c[sl], Jdq_c[sl], g)

        e = slice(n[-2], n[-1])
        v = slice(0, n[-2])
        if law == CONVENTIONAL:
            return [target_rows(e, imp.M[e, e], imp.B[e, e], imp.K[e, e])]
        if law == SECOND:
            out = [target_rows(e, imp.M[e, e], imp.B[e, e], imp.K[e, e])]
            if self.n_v:
                out.append(target_rows(v, imp.M[v, v], imp.B[v, v], imp.K[v, v]))
            return out
        # First approach: realised impedance of the optimal joint impedance, (17)-(37).
        Mj, Bj, Kj = laws.optimal_joint_impedance(J_c, imp, self.W)
        Mt, Bt, Kt = (laws.realised_task_matrix(J_c, A) for A in (Mj, Bj, Kj))
        allp = slice(0, n[-1])
        # (34) keeps the term J_c^T (M~_c - M_c) Jdot_c qd.
        return [target_rows(allp, Mt, Bt, Kt, extra=(Mt - imp.M) @ Jdq_c)]

    @staticmethod
    def solve_levels(M: np.ndarray, qdd_nat: np.ndarray, levels) -> tuple[np.ndarray, list[int]]:
        """Prioritised least squares, remaining freedom closest to qdd_nat in the metric M.

        Works in u = L^T qdd (M = L L^T), where the metric is Euclidean; Z spans the freedom
        left by the levels solved so far.
        """
        L = np.linalg.cholesky(M)
        Lt_inv = np.linalg.inv(L.T)
        u = L.T @ qdd_nat
        Z = np.eye(M.shape[0])
        ranks = []
        for A, b in levels:
            if Z.shape[1] == 0 or A.shape[0] == 0:
                ranks.append(0)
                continue
            AL = A @ Lt_inv
            AZ = AL @ Z
            res = b - AL @ u
            U, s, Vt = np.linalg.svd(AZ, full_matrices=True)
            # Rank against the level's own size before the higher levels took their part:
            # what they already fixed leaves round-off here, which must count as zero.
            scale = np.linalg.norm(AL, 2)
            r = int(np.sum(s > RANK_RTOL * max(scale, np.finfo(float).tiny)))
            y = Vt[:r].T @ ((U[:, :r].T @ res) / s[:r])
            u = u + Z @ y
            Z = Z @ Vt[r:].T
            ranks.append(r)
        return Lt_inv @ u, ranks

    # ------------------------------------------------------------------ the step
    def evaluate(self, t: float, q, qd, F_e, F_v=None, return_info: bool = False):
        q, qd = np.asarray(q, float), np.asarray(qd, float)
        F_e = np.asarray(F_e, float)
        F_v = np.zeros(self._slices[-2]) if F_v is None or self.n_v == 0 else np.asarray(F_v, float)
        self._F_c = np.concatenate([F_v, F_e])
        arm = self.arm
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd)) and np.all(np.isfinite(F_e))
                and np.all(np.isfinite(F_v))):
            raise ValueError("controller input holds NaN or Inf")
        M, h = arm.dynamics(q, qd)
        J_c, Jdq_c, _, dX, dXd, Add = self.task_state(t, q, qd)
        J_e, J_v = J_c[self._slices[-2]:], J_c[: self._slices[-2]]
        tau_d = self.dissipation(M, J_e, J_v, qd)
        JtF = J_c.T @ self._F_c
        qdd_nat = np.linalg.solve(M, JtF + tau_d)
        qdd, ranks = self.solve_levels(M, qdd_nat, self.levels(M, J_c, Jdq_c, dX, dXd, Add))
        tau = M @ qdd + h - JtF
        if return_info:
            return tau, StepInfo(qdd=qdd, tau_dissip=tau_d, level_ranks=ranks)
        return tau
