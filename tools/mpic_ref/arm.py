"""Planar N-link serial arm: kinematics of any point on any link, and dynamics.

Conventions (used everywhere in the project, C++ and Python alike):
  * Joints and links are numbered 1..N as in the paper; link k rotates about joint k.
  * q[k-1] [rad] is the angle of link k relative to link k-1 (link 0 = world x axis).
  * The absolute angle of link k is phi_k = q_1 + ... + q_k [rad].
  * A point on link k at distance s [m] from joint k has the task coordinates
    X = (x [m], y [m], phi_k [rad]) in the world frame (l = 3); l = 2 keeps (x, y).
  * The arm moves in the horizontal plane unless gravity_mps2 > 0, in which case gravity
    acts along the world -y axis.

The paper's motion equation (5): M(q) qdd + h(q, qd) = tau + J_e^T F_e + J_v^T F_v, where h
collects centrifugal, Coriolis, gravity and viscous friction torques.

M and h are built here from the link-centre Jacobians (Kane's form: M = sum m J_c^T J_c +
I J_w^T J_w, h = sum m J_c^T (Jdot_c qd) + gravity + friction). rnea.py holds an independent
recursive Newton-Euler derivation that the tests compare against.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

MIN_JOINTS = 2
MAX_JOINTS = 6


@dataclass(frozen=True)
class Link:
    """Parameters of one rigid link."""

    length_m: float  # joint k to joint k+1 [m]
    mass_kg: float  # [kg]
    com_m: float  # distance of the centre of mass from joint k along the link [m]
    inertia_kgm2: float  # moment of inertia about the centre of mass [kg m^2]


# Table I of the paper: every link of the six-joint planar manipulator.
TABLE_I_LINK = Link(length_m=0.4, mass_kg=3.0, com_m=0.2, inertia_kgm2=0.32)


@dataclass(frozen=True)
class Arm:
    links: tuple[Link, ...]
    gravity_mps2: float = 0.0  # magnitude of gravity along world -y [m/s^2]; 0 = horizontal plane
    friction_Nms: tuple[float, ...] = field(default=())  # viscous joint friction per joint [Nm/(rad/s)]

    def __post_init__(self) -> None:
        n = len(self.links)
        if not MIN_JOINTS <= n <= MAX_JOINTS:
            raise ValueError(f"arm must have {MIN_JOINTS}..{MAX_JOINTS} joints, got {n}")
        for k, link in enumerate(self.links, start=1):
            vals = (link.length_m, link.mass_kg, link.com_m, link.inertia_kgm2)
            if not all(np.isfinite(vals)):
                raise ValueError(f"link {k}: parameters must be finite, got {link}")
            if link.length_m <= 0 or link.mass_kg <= 0 or link.inertia_kgm2 < 0:
                raise ValueError(f"link {k}: need length > 0, mass > 0, inertia >= 0, got {link}")
            if not 0.0 <= link.com_m <= link.length_m:
                raise ValueError(f"link {k}: centre of mass {link.com_m} m is off the link")
        if self.gravity_mps2 < 0 or not np.isfinite(self.gravity_mps2):
            raise ValueError("gravity_mps2 must be finite and >= 0")
        fr = tuple(self.friction_Nms) if self.friction_Nms else (0.0,) * n
        if len(fr) != n or any((not np.isfinite(b)) or b < 0 for b in fr):
            raise ValueError(f"friction_Nms must hold {n} finite values >= 0")
        object.__setattr__(self, "friction_Nms", fr)
        # Cached arrays for vectorised kinematics.
        object.__setattr__(self, "_L", np.array([l.length_m for l in self.links]))
        object.__setattr__(self, "_m", np.array([l.mass_kg for l in self.links]))
        object.__setattr__(self, "_c", np.array([l.com_m for l in self.links]))
        object.__setattr__(self, "_I", np.array([l.inertia_kgm2 for l in self.links]))
        object.__setattr__(self, "_b", np.array(fr))
        object.__setattr__(self, "_lower", np.tril(np.ones((n, n))))

    # ------------------------------------------------------------------ construction
    @staticmethod
    def table1(n: int = 6, gravity_mps2: float = 0.0, friction_Nms: float = 0.0) -> "Arm":
        """The paper's Table I link repeated n times."""
        return Arm(links=(TABLE_I_LINK,) * n, gravity_mps2=gravity_mps2,
                   friction_Nms=(friction_Nms,) * n)

    @property
    def n(self) -> int:
        return len(self.links)

    # ------------------------------------------------------------------ kinematics
    def link_angles(self, q: np.ndarray) -> np.ndarray:
        """Absolute link angles phi_1..phi_N [rad]."""
        return np.cumsum(np.asarray(q, dtype=float))

    def _frames(self, q: np.ndarray):
        """(phi (N,), link directions u (N, 2), joint positions P (N+1, 2)) at q."""
        phi = np.cumsum(np.asarray(q, dtype=float))
        u = np.empty((self.n, 2))
        u[:, 0] = np.cos(phi)
        u[:, 1] = np.sin(phi)
        P = np.zeros((self.n + 1, 2))
        np.cumsum(self._L[:, None] * u, axis=0, out=P[1:])
        return phi, u, P

    def joint_positions(self, q: np.ndarray) -> np.ndarray:
        """(N+1, 2) positions [m] of joint 1 (the base, at the origin) .. joint N and the tip."""
        return self._frames(q)[2]

    def _check_point(self, k: int, s: float) -> None:
        if not 1 <= k <= self.n:
            raise ValueError(f"link index {k} outside 1..{self.n}")
        if not (np.isfinite(s) and 0.0 <= s <= self.links[k - 1].length_m + 1e-12):
            raise ValueError(f"distance {s} m is not on link {k} (length {self.links[k - 1].length_m} m)")

    def point_pose(self, q: np.ndarray, k: int, s: float) -> np.ndarray:
        """X = (x, y, phi_k) of the point at s [m] from joint k on link k, world frame."""
        self._check_point(k, s)
        phi, u, P = self._frames(q)
        p = P[k - 1] + s * u[k - 1]
        return np.array([p[0], p[1], phi[k - 1]])

    def point_jacobian(self, q: np.ndarray, k: int, s: float) -> np.ndarray:
        """Analytic (3, N) Jacobian of point_pose: column j = z x (p - p_joint_j), 1 for phi (j <= k)."""
        self._check_point(k, s)
        return self._point_jacobian(self._frames(q), k, s)

    def point_jacobians(self, q: np.ndarray, points) -> list[np.ndarray]:
        """point_jacobian for several (k, s) at one q, sharing the forward kinematics."""
        fr = self._frames(q)
        out = []
        for k, s in points:
            self._check_point(k, s)
            out.append(self._point_jacobian(fr, k, s))
        return out

    def _point_jacobian(self, frames, k: int, s: float) -> np.ndarray:
        _, u, P = frames
        r = (P[k - 1] + s * u[k - 1]) - P[:k]  # (k, 2): joint j -> point
        J = np.zeros((3, self.n))
        J[0, :k] = -r[:, 1]
        J[1, :k] = r[:, 0]
        J[2, :k] = 1.0
        return J

    def point_kinematics(self, q: np.ndarray, qd: np.ndarray, k: int, s: float):
        """(point_pose, point_jacobian, point_jdot_qdot) from one pass of the forward kinematics."""
        self._check_point(k, s)
        fr = self._frames(q)
        phi, u, P = fr
        p = P[k - 1] + s * u[k - 1]
        return (np.array([p[0], p[1], phi[k - 1]]), self._point_jacobian(fr, k, s),
                self._point_jdot_qdot(u, qd, k, s))

    def point_jdot_qdot(self, q: np.ndarray, qd: np.ndarray, k: int, s: float) -> np.ndarray:
        """Analytic Jdot(q, qd) qd of the point (its acceleration at qdd = 0) [m/s^2, m/s^2, rad/s^2]."""
        self._check_point(k, s)
        return self._point_jdot_qdot(self._frames(q)[1], qd, k, s)

    def _point_jdot_qdot(self, u: np.ndarray, qd: np.ndarray, k: int, s: float) -> np.ndarray:
        w = np.cumsum(np.asarray(qd, dtype=float))  # absolute link angular velocities [rad/s]
        lengths = self._L[:k].copy()
        lengths[k - 1] = s
        a = -(w[:k] ** 2 * lengths) @ u[:k]
        return np.array([a[0], a[1], 0.0])

    # ------------------------------------------------------------------ dynamics
    def _com_terms(self, q: np.ndarray, qd: np.ndarray | None):
        """Link-centre Jacobians (N, 2, N) and, if qd given, their Jdot qd (N, 2), vectorised."""
        _, u, P = self._frames(q)
        pc = P[:-1] + self._c[:, None] * u  # (N, 2) centres of mass
        D = pc[:, None, :] - P[None, :-1, :]  # (k, j, 2): joint j -> centre of link k
        mask = self._lower  # column j acts on link k for j <= k
        Jc = np.stack([-D[:, :, 1] * mask, D[:, :, 0] * mask], axis=1)
        if qd is None:
            return Jc, None
        w2 = np.cumsum(np.asarray(qd, dtype=float)) ** 2
        full = -(w2 * self._L)[:, None] * u  # centripetal term of each whole link
        before = np.vstack([np.zeros(2), np.cumsum(full, axis=0)[:-1]])
        ac = before - (w2 * self._c)[:, None] * u
        return Jc, ac


    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q) [kg m^2], symmetric positive definite (N, N)."""
        Jc, _ = self._com_terms(q, None)
        Jw = self._lower  # row k-1 is d(phi_k)/dq
        return (np.einsum("k,kai,kaj->ij", self._m, Jc, Jc)
                + np.einsum("k,ki,kj->ij", self._I, Jw, Jw))

    def bias(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """h(q, qd) [Nm]: centrifugal and Coriolis + gravity + viscous friction (the paper's h)."""
        Jc, ac = self._com_terms(q, qd)
        h = np.einsum("k,kai,ka->i", self._m, Jc, ac)
        if self.gravity_mps2:
            g_world = np.array([0.0, -self.gravity_mps2])
            h -= np.einsum("k,kai,a->i", self._m, Jc, g_world)
        return h + self._b * np.asarray(qd, dtype=float)

    def dynamics(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(M(q), h(q, qd)) from one pass of the kinematics; same values as mass_matrix, bias."""
        Jc, ac = self._com_terms(q, qd)
        Jw = self._lower
        M = (np.einsum("k,kai,kaj->ij", self._m, Jc, Jc)
             + np.einsum("k,ki,kj->ij", self._I, Jw, Jw))
        h = np.einsum("k,kai,ka->i", self._m, Jc, ac)
        if self.gravity_mps2:
            h -= np.einsum("k,kai,a->i", self._m, Jc, np.array([0.0, -self.gravity_mps2]))
        return M, h + self._b * np.asarray(qd, dtype=float)

    def forward_dynamics(self, q, qd, tau) -> np.ndarray:
        """qdd [rad/s^2] from (5) with the external forces already mapped into tau."""
        M, h = self.dynamics(q, qd)
        return np.linalg.solve(M, np.asarray(tau, dtype=float) - h)

    def kinetic_energy(self, q, qd) -> float:
        qd = np.asarray(qd, dtype=float)
        return 0.5 * float(qd @ self.mass_matrix(q) @ qd)

    def potential_energy(self, q) -> float:
        if not self.gravity_mps2:
            return 0.0
        ys = np.array([self.point_pose(q, k, self._c[k - 1])[1] for k in range(1, self.n + 1)])
        return float(self.gravity_mps2 * self._m @ ys)
