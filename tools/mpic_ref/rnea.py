"""Recursive Newton-Euler inverse dynamics of the planar N-link arm (Luh, Walker, Paul [26]).

An independent second derivation of the motion equation (5),

    tau = M(q) qdd + h(q, qd),

with h = centrifugal and Coriolis + gravity + viscous joint friction (the paper's h).  It uses
only the link parameters of an arm.Arm (length_m, mass_kg, com_m, inertia_kgm2, gravity_mps2,
friction_Nms) and none of arm.py's Jacobians, mass matrix or bias, so the tests can compare
the two formulations.

Conventions (the project's, see arm.py):
  * q[k-1] [rad] is the angle of link k relative to link k-1 (link 0 = world x axis); the
    absolute angle of link k is phi_k = q_1 + ... + q_k; joint 1 is at the world origin.
  * link k runs from joint k to joint k+1 (length L_k [m]); its centre of mass lies on the
    link at c_k [m] from joint k; I_k [kg m^2] is its moment of inertia about that centre.
  * gravity (magnitude g [m/s^2]) acts along world -y.

Planar recursion (2-D vectors, scalar angular quantities, z x v = (-v_y, v_x)):
  forward, k = 1..N, with the base "accelerating upwards" by g to account for gravity:
      w_k = w_{k-1} + qd_k,            al_k = al_{k-1} + qdd_k              [rad/s, rad/s^2]
      a_ck  = a_k + al_k z x (c_k e_k) - w_k^2 c_k e_k                       [m/s^2]
      a_k+1 = a_k + al_k z x (L_k e_k) - w_k^2 L_k e_k,   a_1 = (0, g)
  backward, k = N..1 (f_k, n_k: force [N] and moment [Nm] of link k-1 on link k at joint k):
      f_k = f_{k+1} + m_k a_ck
      n_k = n_{k+1} + (L_k e_k) x f_{k+1} + (c_k e_k) x (m_k a_ck) + I_k al_k
      tau_k = n_k + b_k qd_k
where e_k = (cos phi_k, sin phi_k) and a x b = a_x b_y - a_y b_x.
"""
from __future__ import annotations

import numpy as np

from .arm import Arm


def _vector(x, n: int, name: str) -> np.ndarray:
    v = np.asarray(x, dtype=float)
    if v.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be finite")
    return v


def _cross(a: np.ndarray, b: np.ndarray) -> float:
    """z component of the planar cross product a x b."""
    return float(a[0] * b[1] - a[1] * b[0])


def _zcross(al: float, r: np.ndarray) -> np.ndarray:
    """(al z) x r for a scalar angular rate/acceleration al and a planar vector r."""
    return np.array([-al * r[1], al * r[0]])


def _recursion(arm: Arm, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray,
               gravity: bool, friction: bool) -> np.ndarray:
    n = arm.n
    links = arm.links
    phi = np.cumsum(q)
    w = np.cumsum(qd)
    al = np.cumsum(qdd)
    e = np.stack([np.cos(phi), np.sin(phi)], axis=1)  # (N, 2) link directions
    g = float(arm.gravity_mps2) if gravity else 0.0

    # Forward pass: accelerations of the centres of mass (gravity as a base acceleration).
    a_joint = np.array([0.0, g])
    a_com = np.empty((n, 2))
    for k in range(n):
        lk = links[k]
        rc = lk.com_m * e[k]
        rl = lk.length_m * e[k]
        a_com[k] = a_joint + _zcross(al[k], rc) - w[k] ** 2 * rc
        a_joint = a_joint + _zcross(al[k], rl) - w[k] ** 2 * rl

    # Backward pass: joint forces and moments.
    tau = np.empty(n)
    f_next = np.zeros(2)
    n_next = 0.0
    for k in range(n - 1, -1, -1):
        lk = links[k]
        ma = lk.mass_kg * a_com[k]
        f_k = f_next + ma
        n_k = (n_next + _cross(lk.length_m * e[k], f_next) + _cross(lk.com_m * e[k], ma)
               + lk.inertia_kgm2 * al[k])
        tau[k] = n_k
        f_next, n_next = f_k, n_k
    if friction:
        tau = tau + np.asarray(arm.friction_Nms, dtype=float) * qd
    return tau


def rnea(arm: Arm, q, qd, qdd) -> np.ndarray:
    """Joint torques tau [Nm] = M(q) qdd + h(q, qd) of the motion equation (5).

    q [rad], qd [rad/s], qdd [rad/s^2]: shape (N,) each.  h holds centrifugal/Coriolis,
    gravity (arm.gravity_mps2 along world -y) and viscous friction (arm.friction_Nms [Nm s]).
    """
    n = arm.n
    q = _vector(q, n, "q")
    qd = _vector(qd, n, "qd")
    qdd = _vector(qdd, n, "qdd")
    return _recursion(arm, q, qd, qdd, gravity=True, friction=True)


def mass_matrix_from_rnea(arm: Arm, q) -> np.ndarray:
    """M(q) [kg m^2] (N, N): column i is the RNEA torque for qd = 0, qdd = e_i.

    Gravity and friction are switched off inside the recursion (rather than subtracted as
    rnea(q, 0, e_i) - rnea(q, 0, 0)), so no cancellation error enters; with qd = 0 the
    velocity terms vanish identically.
    """
    n = arm.n
    q = _vector(q, n, "q")
    z = np.zeros(n)
    eye = np.eye(n)
    return np.column_stack([_recursion(arm, q, z, eye[i], gravity=False, friction=False)
                            for i in range(n)])
