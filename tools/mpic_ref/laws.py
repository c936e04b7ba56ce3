"""The paper's control laws, written as the paper writes them (continuous time).

These are the literal formulas, with the measured joint acceleration qdd as an input where the
paper feeds it back ((11), (34), (38), (47), (48)).  They serve the property tests of the
paper's claims and the fixed-point check of the discrete-time realisation in controller.py;
they are not what runs in closed loop (see docs/discrete_time.md for why).

Equation and section numbers are those of T. Tsuji, A. Jazidie and M. Kaneko, "Multi-Point
Impedance Control for Redundant Manipulators", IEEE Trans. SMC-B, 1996. Notation: M (m x m)
arm inertia, J_e (l x m), J_v (n_v l x m), J_c = [J_v; J_e] (Sec. III-A).

The paper's text, converted from print, lost some overbars and dots; the formulas here are
the ones the derivations give:
  * (11), (13): the last term is -J_c^T M_c Jdot_c qd, with the dot (substituting (9) into
    (13) with dXdd_c = J_c dqdd + Jdot_c qd gives (14) only with it);
  * (34): -J_c^T (M~_c dXdd_c + B~_c dXd_c + K~_c dX_c) ... + J_c^T (M~_c - M_c) Jdot_c qd:
    acceleration and velocity deviations, and Jdot_c, in the realised-impedance terms;
  * (38): M_c dXdd_c + B_c dXd_c, likewise;
  * (51) and the text of Sec. V: (I_m - J_e^T J_e-bar^T), with the barred
    J_e-bar = M^-1 J_e^T Lambda;
  * (46): (J_e-bar J_e)^T J_v^T F_v, which is J_e^T J_e-bar^T J_v^T F_v;
  * (52): J_v-bar = M^-1 J_v^T (J_v M^-1 J_v^T)^+ is m x (n_v l), with a pseudo-inverse where
    J_v is rank-deficient.
Lambda is (J_e M^-1 J_e^T)^-1 (the transcription's M_e^-1 is the arm's M^-1: the operational
space kinetic energy matrix [28]; J_e M_e^-1 J_e^T would not even be conformable).
"""
from __future__ import annotations

import numpy as np

# Relative singular-value threshold for ranks and pseudo-inverses in the float64 reference.
RANK_RTOL = 1e-9


def _threshold(s: np.ndarray, rtol: float, scale: float | None) -> float:
    """Singular values at or below this are zero: rtol times the reference scale.

    scale is the size the matrix would have if it were not zero (e.g. |P| |J_v| for P J_v^T);
    without it the matrix's own largest singular value is used, which cannot tell a matrix that
    is zero up to round-off from a full-rank one.
    """
    ref = float(s.max(initial=0.0)) if scale is None else float(scale)
    return rtol * max(ref, np.finfo(float).tiny)


def pinv(A: np.ndarray, rtol: float = RANK_RTOL, scale: float | None = None) -> np.ndarray:
    """Moore-Penrose pseudo-inverse with the rank threshold of _threshold."""
    U, s, Vt = np.linalg.svd(A, full_matrices=False)
    keep = s > _threshold(s, rtol, scale)
    return (Vt[keep].T / s[keep]) @ U[:, keep].T


def rank(A: np.ndarray, rtol: float = RANK_RTOL, scale: float | None = None) -> int:
    s = np.linalg.svd(A, compute_uv=False)
    return int(np.sum(s > _threshold(s, rtol, scale)))


# ----------------------------------------------------------------------- HIC building blocks
def op_space_inertia(M: np.ndarray, J_e: np.ndarray) -> np.ndarray:
    """Lambda = (J_e M^-1 J_e^T)^-1, the operational space kinetic energy matrix (41)."""
    return pinv(J_e @ np.linalg.solve(M, J_e.T))


def jbar(M: np.ndarray, J: np.ndarray) -> np.ndarray:
    """Dynamically consistent generalised inverse J-bar = M^-1 J^T (J M^-1 J^T)^+ (42), (52)."""
    MiJt = np.linalg.solve(M, J.T)
    return MiJt @ pinv(J @ MiJt)


def null_projector(M: np.ndarray, J_e: np.ndarray) -> np.ndarray:
    """P = I_m - J_e^T J_e-bar^T, the torque null-space projector of (43), (45)."""
    return np.eye(M.shape[0]) - J_e.T @ jbar(M, J_e).T


def tau_effector(M, J_e, Jdq_e, imp, dX_e, dXd_e, Xdd_d, F_e):
    """Equation (41): end-effector impedance control without inverse Jacobian.

    tau_eff = J_e^T [ Lambda { Xdd^d - M_e^-1 (B_e dXd + K_e dX) - Jdot_e qd } - (I - Lambda M_e^-1) F_e ]
    """
    Lam = op_space_inertia(M, J_e)
    Mei = np.linalg.inv(imp.M)
    l = J_e.shape[0]
    inner = Lam @ (Xdd_d - Mei @ (imp.B @ dXd_e + imp.K @ dX_e) - Jdq_e) - (np.eye(l) - Lam @ Mei) @ F_e
    return J_e.T @ inner


def tau_cancel(M, J_e, J_v, F_v):
    """Cancellation torque of (46): -(J_e-bar J_e)^T J_v^T F_v^ext = -J_e^T J_e-bar^T J_v^T F_v."""
    return -J_e.T @ (jbar(M, J_e).T @ (J_v.T @ F_v))


def tau_add_from_star(M, J_e, tau_star):
    """Equation (45): tau_add = (I - J_e^T J_e-bar^T) tau_add^*, the optimum of (44)."""
    return null_projector(M, J_e) @ tau_star


def tau_add_star(M, J_e, J_v, Jdq_v, imp_v, dX_v, dXd_v, Xdd_d_v, qdd, tau_eff, F_e, F_v):
    """Equation (47), with dXdd_v = J_v qdd + Jdot_v qd - Xdd_v^d."""
    dXdd_v = J_v @ qdd + Jdq_v - Xdd_d_v
    return (-J_v.T @ (imp_v.M @ dXdd_v + imp_v.B @ dXd_v + imp_v.K @ dX_v) - tau_eff
            + J_e.T @ (jbar(M, J_e).T @ (J_v.T @ F_v)) - J_e.T @ F_e + M @ qdd)


def tau_add(M, J_e, J_v, Jdq_v, imp_v, dX_v, dXd_v, Xdd_d_v, qdd):
    """Equation (48): tau_add = -P J_v^T (M_v dXdd_v + B_v dXd_v + K_v dX_v) + P M qdd."""
    P = null_projector(M, J_e)
    dXdd_v = J_v @ qdd + Jdq_v - Xdd_d_v
    return -P @ (J_v.T @ (imp_v.M @ dXdd_v + imp_v.B @ dXd_v + imp_v.K @ dX_v)) + P @ (M @ qdd)


def tau_dissip_51(M, J_e, qd, d_Nms):
    """Equation (51): -d (I - J_e^T J_e-bar^T) qd, for the conventional controller."""
    return -d_Nms * (null_projector(M, J_e) @ qd)


def tau_dissp_52(M, J_e, J_v, qd, d_Nms):
    """Equation (52): -d P [I - (J_v-bar^T P)^+ (J_v-bar^T P)] qd; acts where neither target does."""
    P = null_projector(M, J_e)
    Jvb = jbar(M, J_v)
    X = Jvb.T @ P
    # X is exactly zero when J_v adds nothing to J_e (a point on the last link with l = 3):
    # judge its rank against the size of its factors, not its own round-off.
    Xp = pinv(X, scale=np.linalg.norm(Jvb, 2) * np.linalg.norm(P, 2))
    return -d_Nms * (P @ ((np.eye(M.shape[0]) - Xp @ X) @ qd))


def residual_50(M, J_e, J_v, imp_v, dXdd_v, dXd_v, dX_v, F_v):
    """Left side of (50): (I - J_e^T J_e-bar^T) J_v^T (M_v dXdd + B_v dXd + K_v dX - F_v)."""
    return null_projector(M, J_e) @ (J_v.T @ (imp_v.M @ dXdd_v + imp_v.B @ dXd_v + imp_v.K @ dX_v - F_v))


# ----------------------------------------------------------------------- first approach
def max_rank_decomposition(J_c: np.ndarray, rtol: float = RANK_RTOL):
    """(17): J_c = J_ca J_cb with rank J_ca = rank J_cb = rank J_c = p (from the SVD)."""
    U, s, Vt = np.linalg.svd(J_c, full_matrices=False)
    p = int(np.sum(s > rtol * s.max()))
    return U[:, :p] * s[:p], Vt[:p]


def optimal_joint_matrix(J_c: np.ndarray, A_c: np.ndarray, W: np.ndarray, rtol: float = RANK_RTOL):
    """(19)-(33): optimal joint matrix for one of M_c, B_c, K_c (A_c nonsingular).

    A_jb = (J_w^T J_w) (J_w^T W A_c^-1 W^T J_w)^-1 (J_w^T J_w),  J_w = W J_ca    (27), (30), (32)
    A_j  = J_cb^T A_jb J_cb                                                   (20), (31), (33)
    """
    J_ca, J_cb = max_rank_decomposition(J_c, rtol)
    J_w = W @ J_ca
    G = J_w.T @ J_w
    A_jb = G @ np.linalg.solve(J_w.T @ W @ np.linalg.solve(A_c, W.T @ J_w), G)
    return J_cb.T @ A_jb @ J_cb, A_jb, J_ca, J_cb


def optimal_joint_impedance(J_c, imp_c, W, rtol: float = RANK_RTOL):
    """(M_j, B_j, K_j) of (20)/(27), (30)-(31), (32)-(33)."""
    return tuple(optimal_joint_matrix(J_c, A, W, rtol)[0] for A in (imp_c.M, imp_c.B, imp_c.K))


def realised_task_matrix(J_c: np.ndarray, A_j: np.ndarray, rtol: float = RANK_RTOL) -> np.ndarray:
    """(35)-(37): A~_c = (J_c^T)^+ A_j J_c^+."""
    Jp = pinv(J_c, rtol)
    return Jp.T @ A_j @ Jp


def cost_G1(A_c: np.ndarray, J_ca: np.ndarray, A_jb_inv: np.ndarray, W: np.ndarray) -> float:
    """(22)-(23): ||W (A_c^-1 - J_ca A_jb^-1 J_ca^T) W^T||_F."""
    D = W @ (np.linalg.inv(A_c) - J_ca @ A_jb_inv @ J_ca.T) @ W.T
    return float(np.sqrt(np.trace(D.T @ D)))


def tau_imp_34(M, J_c, Jdq_c, imp_c, imp_real, dX_c, dXd_c, Xdd_d_c, qdd):
    """(34): -J_c^T (M~ dXdd + B~ dXd + K~ dX) + M qdd + J_c^T (M~ - M_c) Jdot_c qd."""
    dXdd = J_c @ qdd + Jdq_c - Xdd_d_c
    Mt, Bt, Kt = imp_real.M, imp_real.B, imp_real.K
    return (-J_c.T @ (Mt @ dXdd + Bt @ dXd_c + Kt @ dX_c) + M @ qdd
            + J_c.T @ ((Mt - imp_c.M) @ Jdq_c))


def tau_imp_38(M, J_c, Jdq_c, imp_c, dX_c, dXd_c, Xdd_d_c, qdd):
    """(38), the redundant case: -J_c^T (M_c dXdd + B_c dXd + K_c dX) + M qdd."""
    dXdd = J_c @ qdd + Jdq_c - Xdd_d_c
    return -J_c.T @ (imp_c.M @ dXdd + imp_c.B @ dXd_c + imp_c.K @ dX_c) + M @ qdd


def tau_imp_11(M, J_c, Jdq_c, imp_c, joint_imp, dtheta, dthetad, dthetadd, qdd):
    """(11): -M_j dqdd - B_j dqd - K_j dq + M qdd - J_c^T M_c Jdot_c qd (joint-space form)."""
    Mj, Bj, Kj = joint_imp
    return -Mj @ dthetadd - Bj @ dthetad - Kj @ dtheta + M @ qdd - J_c.T @ (imp_c.M @ Jdq_c)


def block_diag(*blocks: np.ndarray) -> np.ndarray:
    n = sum(b.shape[0] for b in blocks)
    out = np.zeros((n, n))
    i = 0
    for b in blocks:
        k = b.shape[0]
        out[i:i + k, i:i + k] = b
        i += k
    return out
