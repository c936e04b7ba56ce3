"""Analytic response of a target impedance M xdd + B xd + K x = F (6), (7) to a constant force.

The deviation starts at rest, x(0) = xd(0) = 0.  For an invertible M the response at the sample
instants comes from the exact transition of the linear system (matrix exponential; critically
damped axes such as the paper's rotation axis need no special case).  Diagonal targets with
zero-inertia axes are handled per axis: first order (M = 0, B > 0), static (M = B = 0, K > 0),
and free (M = B = K = 0: no target, NaN).
"""
from __future__ import annotations

import numpy as np

from .tasks import Impedance

TAYLOR_TERMS = 24  # terms of the Taylor series after scaling; |A dt| <= 0.5 makes them ample


def expm(A: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring with a truncated Taylor series."""
    norm = np.linalg.norm(A, 1)
    sq = max(0, int(np.ceil(np.log2(norm / 0.5)))) if norm > 0.5 else 0
    As = A / 2.0**sq
    E = np.eye(A.shape[0])
    term = np.eye(A.shape[0])
    for k in range(1, TAYLOR_TERMS):
        term = term @ As / k
        E = E + term
    for _ in range(sq):
        E = E @ E
    return E


def _response_invertible(M, B, K, F, t):
    l = M.shape[0]
    Mi = np.linalg.inv(M)
    A = np.block([[np.zeros((l, l)), np.eye(l)], [-Mi @ K, -Mi @ B]])
    # Augment with the constant input so one exponential propagates the forced response.
    Aug = np.zeros((2 * l + 1, 2 * l + 1))
    Aug[: 2 * l, : 2 * l] = A
    Aug[l: 2 * l, 2 * l] = Mi @ F
    dt = np.diff(t)
    if dt.size and not np.allclose(dt, dt[0], rtol=1e-9, atol=1e-12):
        raise ValueError("target response needs a uniform time grid")
    Phi = expm(Aug * (dt[0] if dt.size else 0.0))
    z = np.zeros(2 * l + 1)
    z[-1] = 1.0
    out = np.empty((t.size, l))
    for i in range(t.size):
        out[i] = z[:l]
        z = Phi @ z
    return out


def _response_scalar(m, b, k, f, t):
    if m > 0:
        return _response_invertible(np.array([[m]]), np.array([[b]]), np.array([[k]]), np.array([f]), t)[:, 0]
    if b > 0:
        if k > 0:
            return f / k * (1.0 - np.exp(-k / b * t))
        return f / b * t
    if k > 0:
        return np.full(t.shape, f / k)
    return np.full(t.shape, np.nan)


def step_response(imp: Impedance, F: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(T, l) deviation x(t) of the target under the constant force F, from rest."""
    t = np.asarray(t, float)
    F = np.asarray(F, float)
    M, B, K = (np.asarray(a, float) for a in (imp.M, imp.B, imp.K))
    if np.linalg.matrix_rank(M) == M.shape[0]:
        return _response_invertible(M, B, K, F, t)
    if all(np.count_nonzero(a - np.diag(np.diag(a))) == 0 for a in (M, B, K)):
        return np.stack([_response_scalar(M[i, i], B[i, i], K[i, i], F[i], t) for i in range(M.shape[0])], axis=1)
    return np.full((t.size, M.shape[0]), np.nan)  # coupled singular target: no closed form here


def free_axes(imp: Impedance) -> np.ndarray:
    """Boolean mask of axes with zero target inertia, viscosity and stiffness (no target)."""
    z = [np.all(np.asarray(a)[i] == 0) and np.all(np.asarray(a)[:, i] == 0)
         for a in (imp.M, imp.B, imp.K) for i in range(imp.M.shape[0])]
    l = imp.M.shape[0]
    return np.array([z[i] and z[l + i] and z[2 * l + i] for i in range(l)])
