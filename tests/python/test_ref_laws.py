"""The paper's claims (Secs. III-IV, Appendices A-B), checked on the literal laws of mpic_ref.laws.

Each test compares a law against a quantity computed independently here: the dynamically
consistent inverse J-bar = M^-1 J^T (J M^-1 J^T)^-1 with np.linalg.inv / pinv, (14) and (28)
written out directly, (27) from an arbitrary maximum-rank decomposition, the plant's
acceleration from the motion equation, and so on.  Arms: the six-link Table I arm
(Arm.table1(6)) and random arms; configurations random with fixed seeds.
"""
from __future__ import annotations

import numpy as np
import pytest

from mpic_ref import laws
from mpic_ref.arm import Arm, Link
from mpic_ref.rnea import rnea
from mpic_ref.tasks import Impedance, TaskPoint

L1 = 0.4  # Table I link length [m]
MID = 0.5 * L1
# Identities that hold exactly in exact arithmetic: residuals are round-off of products of a
# few O(1)..O(1e2)-conditioned matrices, ~1e-14 relative; 1e-9 leaves a wide margin and is
# still ~1e9 below the size of the terms that would survive if an identity were wrong.
TOL = 1e-9


def rel(x, scale) -> float:
    return float(np.abs(np.asarray(x)).max() / max(float(scale), 1e-300))


def random_arm(rng, n: int, gravity: float = 9.81, friction: bool = True) -> Arm:
    links = []
    for _ in range(n):
        L = rng.uniform(0.25, 0.6)
        links.append(Link(length_m=L, mass_kg=rng.uniform(0.5, 4.0), com_m=rng.uniform(0.2, 0.8) * L,
                          inertia_kgm2=rng.uniform(0.01, 0.3)))
    return Arm(links=tuple(links), gravity_mps2=gravity,
               friction_Nms=tuple(rng.uniform(0.1, 1.0, n)) if friction else ())


def random_q(rng, n: int) -> np.ndarray:
    return rng.uniform(-np.pi, np.pi, n)


def spd(rng, k: int, lo: float = 0.2, hi: float = 5.0) -> np.ndarray:
    Q, _ = np.linalg.qr(rng.normal(size=(k, k)))
    return (Q * rng.uniform(lo, hi, k)) @ Q.T


def random_impedance(rng, k: int) -> Impedance:
    return Impedance(spd(rng, k), spd(rng, k), spd(rng, k))


def jbar_ref(M, J):
    """J-bar = M^-1 J^T (J M^-1 J^T)^+ computed independently of laws.jbar."""
    Mi = np.linalg.inv(M)
    return Mi @ J.T @ np.linalg.pinv(J @ Mi @ J.T, rcond=1e-10)


def task(arm: Arm, q, qd, points, l: int):
    """(J_e, Jdq_e, J_v, Jdq_v) for the end-effector (tip of link N) and virtual points (k, s)."""
    z = np.zeros(arm.n) if qd is None else qd
    ee = TaskPoint(link=arm.n, s_m=arm.links[-1].length_m, dim=l)
    _, J_e, a_e = ee.evaluate(arm, q, z)
    Jv, av = [], []
    for k, s in points:
        _, J, a = TaskPoint(link=k, s_m=s, dim=l).evaluate(arm, q, z)
        Jv.append(J)
        av.append(a)
    J_v = np.vstack(Jv) if Jv else np.zeros((0, arm.n))
    a_v = np.concatenate(av) if av else np.zeros(0)
    return J_e, a_e, J_v, a_v


# Configurations are drawn away from kinematic singularities: with cond(J) <= MAX_COND the
# round-off of the formulas below (which square condition numbers, e.g. (27) with W) stays
# < ~1e-11 relative, well inside TOL.
MAX_COND = 200.0


def cond_nonzero(J) -> float:
    """Condition number of J on its numerically non-zero singular values."""
    s = np.linalg.svd(J, compute_uv=False)
    return float(s[0] / s[laws.rank(J) - 1])


def sample_q(rng, arm: Arm, l: int, points, max_cond: float = MAX_COND) -> np.ndarray:
    """Random q with cond(J_e) and cond(J_c) (on its rank) at most max_cond."""
    for _ in range(1000):
        q = random_q(rng, arm.n)
        J_e, _, J_v, _ = task(arm, q, None, points, l)
        if cond_nonzero(J_e) <= max_cond and cond_nonzero(np.vstack([J_v, J_e])) <= max_cond:
            return q
    raise AssertionError("no well-conditioned configuration found")


# Virtual end-point placements on the six-link Table I arm: (name, l, points).
SIX_LINK_CASES = [
    ("redundant-l2-mid3", 2, [(3, MID)]),  # J_c 4x6, full row rank
    ("nonsingular-l3-mid3", 3, [(3, MID)]),  # J_c 6x6 square, full rank (Figs. 6, 7)
    ("singular-l3-mid4", 3, [(4, MID)]),  # J_c 6x6, rank 5 (Figs. 8, 9)
    ("two-l2-mid1-mid3", 2, [(1, MID), (3, MID)]),  # J_v rank-deficient: J_v-bar needs pinv
    ("two-l2-mid2-mid4", 2, [(2, MID), (4, MID)]),  # J_c 6x6 square
    ("two-l3-mid2-mid4", 3, [(2, MID), (4, MID)]),  # J_c 9x6 over-constrained
]


# ---------------------------------------------------------------------------------- (49), (42)
def test_49_null_projector_annihilates_JeT():
    rng = np.random.default_rng(49)
    for n, l in [(6, 3), (6, 2), (4, 2), (5, 3)]:
        arm = Arm.table1(n) if n == 6 else random_arm(rng, n)
        for _ in range(10):
            q = sample_q(rng, arm, l, [])
            M = arm.mass_matrix(q)
            J_e, _, _, _ = task(arm, q, None, [], l)
            P = laws.null_projector(M, J_e)
            P_ref = np.eye(n) - J_e.T @ jbar_ref(M, J_e).T
            assert rel(P - P_ref, 1.0) < TOL
            u = rng.normal(size=l)
            f = J_e.T @ u
            assert rel(P @ f, np.abs(f).max()) < TOL
            # P is a non-trivial projector of rank m - l (so (49) is not 0 = 0 by P = 0).
            assert laws.rank(P) == n - l
            assert rel(P @ P - P, 1.0) < TOL


def test_42_tau_add_has_no_effect_on_the_end_effector():
    rng = np.random.default_rng(42)
    arm = Arm.table1(6)
    for name, l, points in SIX_LINK_CASES:
        for _ in range(5):
            q, qd, qdd = sample_q(rng, arm, l, points), rng.normal(size=6), rng.normal(size=6)
            M = arm.mass_matrix(q)
            J_e, a_e, J_v, a_v = task(arm, q, qd, points, l)
            Jb_e = jbar_ref(M, J_e)
            # (45) for a random desired torque.
            ts = rng.normal(0, 5, 6)
            ta = laws.tau_add_from_star(M, J_e, ts)
            assert rel(Jb_e.T @ ta, np.abs(ts).max()) < TOL, name
            assert np.abs(Jb_e.T @ ts).max() > 1e-2  # the projector does something
            # (48) with random impedance, deviations, accelerations.
            nv = J_v.shape[0]
            imp_v = random_impedance(rng, nv)
            ta = laws.tau_add(M, J_e, J_v, a_v, imp_v, rng.normal(size=nv), rng.normal(size=nv),
                              rng.normal(size=nv), qdd)
            assert np.abs(ta).max() > 1e-3, name
            assert rel(Jb_e.T @ ta, np.abs(ta).max()) < TOL, name


# ---------------------------------------------------------------------------------- (51)-(54)
@pytest.mark.parametrize("name,l,points", SIX_LINK_CASES, ids=[c[0] for c in SIX_LINK_CASES])
def test_53_54_dissipation_is_invisible_to_both_targets(name, l, points):
    rng = np.random.default_rng(53)
    arm = Arm.table1(6)
    d = 10.0  # [Nm/(rad/s)], Sec. V
    nonzero = n_free = 0
    for _ in range(8):
        q, qd = sample_q(rng, arm, l, points), rng.normal(size=6)
        M = arm.mass_matrix(q)
        J_e, _, J_v, _ = task(arm, q, qd, points, l)
        Jb_e, Jb_v = jbar_ref(M, J_e), jbar_ref(M, J_v)
        t52 = laws.tau_dissp_52(M, J_e, J_v, qd, d)
        scale = d * np.abs(qd).max() * np.abs(np.eye(6) - J_e.T @ Jb_e.T).max()
        assert rel(Jb_e.T @ t52, scale) < TOL  # (53)
        assert rel(Jb_v.T @ t52, scale * max(1.0, np.abs(Jb_v).max())) < TOL  # (54)
        t51 = laws.tau_dissip_51(M, J_e, qd, d)
        assert np.abs(t51).max() > 1e-3
        assert rel(Jb_e.T @ t51, scale) < TOL
        # (52) is non-zero exactly when J_c leaves internal freedom (dim null J_c > 0).
        J_c = np.vstack([J_v, J_e])
        free = 6 - laws.rank(J_c)
        if free == 0:
            assert np.abs(t52).max() < 1e-9 * scale
        else:
            n_free += 1
            nonzero += np.abs(t52).max() > 1e-3 * scale
    assert nonzero == n_free  # where (52) can act, the checks above were not on zero vectors


# ---------------------------------------------------------------------------------- (B.3)-(B.6)
def test_B3_B4_and_optimality_of_45():
    rng = np.random.default_rng(3)
    for n, l in [(6, 3), (6, 2), (3, 2), (5, 3)]:
        arm = Arm.table1(n) if n == 6 else random_arm(rng, n)
        for _ in range(10):
            q = sample_q(rng, arm, l, [])
            M = arm.mass_matrix(q)
            Mi = np.linalg.inv(M)
            J_e = task(arm, q, None, [], l)[0]
            Jb = laws.jbar(M, J_e)
            assert rel(Jb - jbar_ref(M, J_e), np.abs(Jb).max()) < TOL
            assert rel(J_e @ Jb - np.eye(l), 1.0) < TOL  # J-bar is a right inverse
            s = np.abs(Mi).max()
            # (B.3)
            B3a = Jb @ J_e @ Mi @ J_e.T @ Jb.T
            B3b = Jb @ J_e @ Mi
            B3c = Mi @ J_e.T @ Jb.T
            assert rel(B3a - B3b, s) < TOL and rel(B3b - B3c, s) < TOL
            # (B.4)
            P = np.eye(n) - J_e.T @ Jb.T
            assert rel(P.T @ Mi - Mi @ P, s) < TOL
            # (B.6): (45) minimises (44) over the null space (43).
            ts = rng.normal(size=n)

            def G2(t):
                return float((ts - t) @ Mi @ (ts - t))

            best = G2(laws.tau_add_from_star(M, J_e, ts))
            for _ in range(20):
                z = rng.normal(size=n)
                assert G2(P @ z) >= best * (1 - 1e-12) - 1e-15
            # ... with zero gradient of (B.1) at z = tau*: P^T M^-1 (tau* - P tau*) = 0.
            assert rel(P.T @ Mi @ (ts - P @ ts), s * np.abs(ts).max()) < TOL


# ---------------------------------------------------------------------------------- Theorem 1
def test_theorem_1_rank_condition():
    rng = np.random.default_rng(1996)
    counts = {True: 0, False: 0}
    special = [(6, 3, [(4, MID)]), (6, 3, [(3, MID)]), (6, 2, [(4, MID)]), (6, 2, [(5, MID)]),
               (6, 2, [(1, MID), (3, MID)]), (3, 2, [(1, MID), (2, MID)]), (4, 3, [(2, MID)])]
    samples = []
    for n, l, pts in special:
        for _ in range(5):
            samples.append((Arm.table1(n), l, pts))
    for _ in range(200):
        n = int(rng.integers(3, 7))
        # N = l = 3 is excluded: there I - J_e^T J_e-bar^T = 0 and the same round-off defect
        # as below applies (test_rank_of_roundoff_matrix_is_zero).
        l = 2 if n == 3 else int(rng.integers(2, 4))
        n_v = int(rng.integers(1, 3))
        arm = Arm.table1(n) if rng.random() < 0.5 else random_arm(rng, n)
        pts = []
        for _ in range(n_v):
            # l = 3 with a virtual point on link N is excluded: there J_v's rows lie in the
            # span of J_e's and (I - J_e^T J_e-bar^T) J_v^T is zero up to round-off, which
            # laws.rank counts as full rank (see test_rank_of_roundoff_matrix_is_zero).
            k = int(rng.integers(1, n + (1 if l == 2 else 0)))
            pts.append((k, float(rng.uniform(0.05, 1.0)) * arm.links[k - 1].length_m))
        samples.append((arm, l, pts))
    checked = 0
    for arm, l, pts in samples:
        q = random_q(rng, arm.n)
        M = arm.mass_matrix(q)
        J_e, _, J_v, _ = task(arm, q, None, pts, l)
        if laws.rank(J_e) < l:  # the theorem's hypothesis (only fails for N < l here)
            continue
        n_v = len(pts)
        J_c = np.vstack([J_v, J_e])
        PJvT = laws.null_projector(M, J_e) @ J_v.T
        lhs = laws.rank(PJvT) == n_v * l
        rhs = laws.rank(J_c) == (n_v + 1) * l
        assert lhs == rhs, (arm.n, l, pts, laws.rank(PJvT), laws.rank(J_c))
        # The proof gives more: rank J_c = l + rank((I - J_e^T J_e-bar^T) J_v^T).
        assert laws.rank(J_c) == l + laws.rank(PJvT)
        counts[lhs] += 1
        checked += 1
    assert checked > 150
    # Both truth values occur in the sample (the equivalence is not vacuous).
    assert counts[True] >= 20 and counts[False] >= 20, counts


# ---------------------------------------------------------------------------------- round-off ranks
# A virtual end-point on the end-effector's link with l = 3: J_v = T J_e for an invertible T,
# so (I - J_e^T J_e-bar^T) J_v^T = 0 and J_v-bar^T (I - J_e^T J_e-bar^T) = 0 exactly; in
# float64 both are ~1e-15.  A rank threshold relative to the matrix's own largest singular
# value counted that round-off as rank 3 (and the controller then divided by ~1e-16: torques
# ~1e17..1e19 Nm).  Ranks are judged against the size of the factors (laws._threshold).


def test_rank_of_roundoff_matrix_is_zero():
    arm = Arm.table1(6)
    q = np.array([0.3, -0.5, 0.8, 0.4, -0.6, 0.7])
    M = arm.mass_matrix(q)
    J_e, _, J_v, _ = task(arm, q, None, [(6, MID)], 3)
    assert laws.rank(np.vstack([J_v, J_e])) == 3  # holds: J_c has rank l
    PJvT = laws.null_projector(M, J_e) @ J_v.T
    assert np.abs(PJvT).max() < 1e-13  # holds: zero up to round-off
    # Theorem 1 (rank J_c = l + rank P J_v^T) needs rank 0 here.
    P = laws.null_projector(M, J_e)
    assert laws.rank(PJvT, scale=np.linalg.norm(P, 2) * np.linalg.norm(J_v, 2)) == 0
    assert laws.rank(PJvT) == 3  # what the purely relative threshold says: the defect


def test_rank_of_zero_null_projector():
    """N = l = 3: J_e is square, I - J_e^T J_e-bar^T = 0; any P J_v^T is round-off."""
    arm = Arm.table1(3)
    q = np.array([0.4, 0.9, -0.7])
    M = arm.mass_matrix(q)
    J_e, _, J_v, _ = task(arm, q, None, [(1, MID)], 3)
    P = laws.null_projector(M, J_e)
    assert np.abs(P).max() < 1e-13  # holds
    # P is a projector: its natural scale is 1.
    assert laws.rank(P, scale=1.0) == 0
    assert laws.rank(P @ J_v.T, scale=np.linalg.norm(J_v, 2)) == 0


def test_52_with_virtual_point_on_the_last_link():
    arm = Arm.table1(6)
    q = np.array([0.3, -0.5, 0.8, 0.4, -0.6, 0.7])
    qd = np.array([0.5, -0.2, 0.1, 0.7, -0.4, 0.3])
    M = arm.mass_matrix(q)
    J_e, _, J_v, _ = task(arm, q, None, [(6, MID)], 3)
    d = 10.0
    # J_v-bar^T P = 0, so the bracket of (52) is I and tau_dissp = -d P qd = tau_dissip_51.
    expected = -d * (laws.null_projector(M, J_e) @ qd)
    got = laws.tau_dissp_52(M, J_e, J_v, qd, d)
    assert np.abs(got - expected).max() < 1e-9 * np.abs(expected).max()


# ---------------------------------------------------------------------------------- (14)-(33)
def eq28(J_c, A_c, W):
    """(28)-(29) written out: (J_wc^T J_wc)(J_wc^T W A_c^-1 W^T J_wc)^-1(J_wc^T J_wc)."""
    Jw = W @ J_c
    G = Jw.T @ Jw
    return G @ np.linalg.inv(Jw.T @ W @ np.linalg.inv(A_c) @ W.T @ Jw) @ G


def eq27_from(J_ca, J_cb, A_c, W):
    """(26), (27), (20) from a given maximum-rank decomposition J_c = J_ca J_cb."""
    Jw = W @ J_ca
    G = Jw.T @ Jw
    A_jb = G @ np.linalg.inv(Jw.T @ W @ np.linalg.inv(A_c) @ W.T @ Jw) @ G
    return J_cb.T @ A_jb @ J_cb, A_jb


def random_W(rng, k):
    return np.diag(rng.choice([-1.0, 1.0], k) * rng.uniform(0.3, 3.0, k))


def first_approach_cases(rng):
    """(kind, J_c) on random configurations: full row rank, full column rank, rank deficient."""
    arm6 = Arm.table1(6)
    specs = [("row", arm6, 2, [(3, MID)]),  # 4x6
             ("row", arm6, 3, [(3, MID)]),  # 6x6
             ("row", arm6, 2, [(2, MID), (4, MID)]),  # 6x6
             ("col", None, 2, None),  # random 3-link arm, two virtual points: 6x3
             ("col", arm6, 3, [(2, MID), (4, MID)]),  # 9x6
             ("col", Arm.table1(4), 3, [(2, MID)]),  # 6x4
             ("singular", arm6, 3, [(4, MID)])]  # 6x6, rank 5
    out = []
    for _ in range(4):
        for kind, arm, l, pts in specs:
            if arm is None:
                arm = random_arm(rng, 3)
                pts = [(1, 0.7 * arm.links[0].length_m), (2, 0.5 * arm.links[1].length_m)]
            J_e, _, J_v, _ = task(arm, sample_q(rng, arm, l, pts), None, pts, l)
            out.append((kind, np.vstack([J_v, J_e])))
    return out


def test_27_reduces_to_14_and_28():
    rng = np.random.default_rng(27)
    kinds = set()
    for kind, J_c in first_approach_cases(rng):
        nc, m = J_c.shape
        p = laws.rank(J_c)
        imp_c = random_impedance(rng, nc)
        W = random_W(rng, nc)
        Mj, Bj, Kj = laws.optimal_joint_impedance(J_c, imp_c, W)
        for A_j, A_c in zip((Mj, Bj, Kj), (imp_c.M, imp_c.B, imp_c.K)):
            if kind == "row":
                assert p == nc
                ref = J_c.T @ A_c @ J_c  # (14)-(16)
                # ... and the realised impedance (35)-(37) is exactly the desired one.
                assert rel(laws.realised_task_matrix(J_c, A_j) - A_c, np.abs(A_c).max()) < TOL
            elif kind == "col":
                assert p == m and nc > m
                ref = eq28(J_c, A_c, W)  # (28)-(33)
                # Not (14): the over-constrained optimum really differs from J_c^T A_c J_c.
                assert rel(ref - J_c.T @ A_c @ J_c, np.abs(ref).max()) > 1e-3
            else:
                continue
            assert rel(A_j - ref, np.abs(ref).max()) < TOL, kind
            assert rel(A_j - A_j.T, np.abs(A_j).max()) < TOL
        kinds.add(kind)
    assert kinds == {"row", "col", "singular"}


def test_27_with_W_dependence():
    """W matters in the over-constrained case and does not in the redundant case."""
    rng = np.random.default_rng(28)
    for kind, J_c in first_approach_cases(rng):
        if kind == "singular":
            continue
        nc = J_c.shape[0]
        A_c = spd(rng, nc)
        A1 = laws.optimal_joint_matrix(J_c, A_c, random_W(rng, nc))[0]
        A2 = laws.optimal_joint_matrix(J_c, A_c, np.eye(nc))[0]
        d = rel(A1 - A2, np.abs(A2).max())
        assert (d < TOL) if kind == "row" else (d > 1e-3)


def test_35_minimises_G1():
    rng = np.random.default_rng(22)
    for kind, J_c in first_approach_cases(rng)[:14]:
        nc = J_c.shape[0]
        A_c = spd(rng, nc)
        W = random_W(rng, nc)
        A_j, A_jb, J_ca, J_cb = laws.optimal_joint_matrix(J_c, A_c, W)
        X = np.linalg.inv(A_jb)
        G0 = laws.cost_G1(A_c, J_ca, X, W)
        # G1 is the distance of the realised inertia (35) from the desired one:
        # pinv(M~_c) = J_ca M_jb^-1 J_ca^T for any maximum-rank decomposition.
        Mt = laws.realised_task_matrix(J_c, A_j)
        D = W @ (np.linalg.inv(A_c) - np.linalg.pinv(Mt, rcond=1e-10)) @ W.T
        assert abs(np.sqrt(np.trace(D.T @ D)) - G0) < 1e-8 * (1 + G0)
        if kind == "row":
            assert G0 < 1e-9  # realised exactly
        else:
            assert G0 > 1e-3  # over-constrained / singular: no exact realisation
        p = X.shape[0]
        scale = np.abs(X).max()
        for _ in range(30):
            S = rng.normal(size=(p, p))
            S = 0.5 * (S + S.T)
            eps = 1e-4 * scale / np.abs(S).max()
            G = laws.cost_G1(A_c, J_ca, X + eps * S, W)
            # Never below the optimum (up to round-off of G1, ~1e-15 relative).
            assert G >= G0 - 1e-12 * (1 + G0), (kind, G - G0)
            # G1^2 is quadratic in the perturbation with zero linear term at the optimum:
            # G^2 - G0^2 = eps^2 ||W J_ca S J_ca^T W^T||^2.  A non-optimal X would show a
            # linear term of relative size ~1/eps = 1e4 here.
            Q = W @ J_ca @ S @ J_ca.T @ W.T
            quad = eps**2 * np.trace(Q.T @ Q)
            assert abs((G**2 - G0**2) - quad) < 1e-3 * quad + 1e-13 * (1 + G0**2), kind
        # A large perturbation increases G1 noticeably.
        S = rng.normal(size=(p, p))
        S = 0.5 * (S + S.T) * scale / np.abs(S).max()
        G_big = laws.cost_G1(A_c, J_ca, X + 0.5 * S, W)
        assert G_big > G0 + 1e-2 * np.linalg.norm(W @ np.linalg.inv(A_c) @ W.T)


def test_22_optimum_for_fig8():
    """(27), (30), (32) give the optimum of (22) for fig8's singular J_c (the middle of link 4
    and the end-effector, rank 5 of 6) with fig8's impedances, at its start posture and around
    it: no random symmetric perturbation of M_jb^-1, B_jb^-1, K_jb^-1 lowers G1."""
    from mpic_ref import scenarios

    sc = scenarios.get("fig8")
    targets = [*sc.virtual_points, sc.end_effector]
    rng = np.random.default_rng(8)
    W = np.eye(6)
    worst = np.inf
    for k in range(6):
        q = np.asarray(sc.q0) + (0 if k == 0 else rng.uniform(-0.2, 0.2, sc.arm.n))
        J_c = np.vstack([pt.point.evaluate(sc.arm, q, 0 * q)[1] for pt in targets])
        assert laws.rank(J_c) == 5
        for attr in ("M", "B", "K"):
            A_c = laws.block_diag(*(getattr(pt.impedance, attr) for pt in targets))
            _, A_jb, J_ca, _ = laws.optimal_joint_matrix(J_c, A_c, W)
            X = np.linalg.inv(A_jb)
            g0 = laws.cost_G1(A_c, J_ca, X, W)
            for _ in range(64):
                D = rng.standard_normal(X.shape)
                D = 0.5 * (D + D.T) * 1e-3 * np.linalg.norm(X)
                worst = min(worst, (laws.cost_G1(A_c, J_ca, X + D, W) - g0) / g0)
    assert worst > 0.0, worst


def test_Mj_invariant_to_maximum_rank_decomposition():
    rng = np.random.default_rng(17)
    for kind, J_c in first_approach_cases(rng):
        nc, m = J_c.shape
        A_c = spd(rng, nc)
        W = random_W(rng, nc)
        A_j, A_jb, J_ca, J_cb = laws.optimal_joint_matrix(J_c, A_c, W)
        p = laws.rank(J_c)
        assert J_ca.shape == (nc, p) and J_cb.shape == (p, m)
        assert rel(J_ca @ J_cb - J_c, np.abs(J_c).max()) < TOL
        for _ in range(3):
            Q1, _ = np.linalg.qr(rng.normal(size=(p, p)))
            Q2, _ = np.linalg.qr(rng.normal(size=(p, p)))
            T = (Q1 * rng.uniform(0.3, 3.0, p)) @ Q2  # invertible, condition number <= 10
            A_j2, A_jb2 = eq27_from(J_ca @ T, np.linalg.solve(T, J_cb), A_c, W)
            assert rel(A_j2 - A_j, np.abs(A_j).max()) < 1e-8, kind
            # M_jb itself changes (T^T M_jb T), so the invariance is not trivial.
            assert rel(A_jb2 - T.T @ A_jb @ T, np.abs(A_jb2).max()) < 1e-8
            assert rel(A_jb2 - A_jb, np.abs(A_jb).max()) > 1e-3
        # A decomposition built differently: J_cb = p independent rows of J_c (QR with the
        # row norms as pivots is not needed: use the SVD row space, rotated), J_ca = J_c J_cb^+.
        Vt = np.linalg.svd(J_c)[2][:p]
        R = np.linalg.qr(rng.normal(size=(p, p)))[0]
        J_cb3 = R @ Vt * 2.0
        J_ca3 = J_c @ np.linalg.pinv(J_cb3)
        A_j3, _ = eq27_from(J_ca3, J_cb3, A_c, W)
        assert rel(A_j3 - A_j, np.abs(A_j).max()) < 1e-8, kind


# ---------------------------------------------------------------------------------- (41) -> (6)
@pytest.mark.parametrize("n,l", [(6, 3), (6, 2), (3, 2), (4, 3)])
def test_41_realises_the_end_effector_impedance(n, l):
    rng = np.random.default_rng(41 + n + l)
    arm = Arm.table1(n, gravity_mps2=9.81, friction_Nms=0.3) if n == 6 else random_arm(rng, n)
    for _ in range(10):
        q, qd = sample_q(rng, arm, l, []), rng.normal(size=n)
        M = arm.mass_matrix(q)
        J_e, a_e, _, _ = task(arm, q, qd, [], l)
        imp = random_impedance(rng, l)
        dX, dXd, Xdd_d, F_e = (rng.normal(size=l) for _ in range(4))
        tau = laws.tau_effector(M, J_e, a_e, imp, dX, dXd, Xdd_d, F_e) + rnea(arm, q, qd, np.zeros(n))
        # The plant: M qdd + h = tau + J_e^T F_e.
        qdd = arm.forward_dynamics(q, qd, tau + J_e.T @ F_e)
        Xdd = J_e @ qdd + a_e
        target = Xdd_d + np.linalg.solve(imp.M, F_e - imp.B @ dXd - imp.K @ dX)  # (6)
        assert rel(Xdd - target, np.abs(target).max()) < 1e-8
        # Without the force term of (41) the impedance is not realised (the test can fail).
        tau0 = tau + J_e.T @ ((np.eye(l) - op_lambda(M, J_e) @ np.linalg.inv(imp.M)) @ F_e)
        qdd0 = arm.forward_dynamics(q, qd, tau0 + J_e.T @ F_e)
        assert rel(J_e @ qdd0 + a_e - target, np.abs(target).max()) > 1e-3


def op_lambda(M, J):
    return np.linalg.inv(J @ np.linalg.solve(M, J.T))


# ---------------------------------------------------------------------------------- (46)+(48) -> (50)
def closed_loop_second_approach(arm, q, qd, l, points, rng, with_dissipation=False):
    """Solve the algebraic loop of the literal law (12), (41), (46), (48) with the plant (5).

    r(qdd) = M qdd + h - tau(qdd) - J_e^T F_e - J_v^T F_v is affine in qdd (the law feeds
    the acceleration back); it is built column by column from the laws' own functions and
    solved with lstsq (in the redundant non-square case the solution set is qdd* + null J_c).
    """
    n = arm.n
    M, h = arm.dynamics(q, qd)
    J_e, a_e, J_v, a_v = task(arm, q, qd, points, l)
    nv = J_v.shape[0]
    imp_e, imp_v = random_impedance(rng, l), random_impedance(rng, nv)
    dX_e, dXd_e, Xdd_de, F_e = (rng.normal(size=l) for _ in range(4))
    dX_v, dXd_v, Xdd_dv, F_v = (rng.normal(size=nv) for _ in range(4))
    t_eff = laws.tau_effector(M, J_e, a_e, imp_e, dX_e, dXd_e, Xdd_de, F_e)
    t_can = laws.tau_cancel(M, J_e, J_v, F_v)
    t_d = laws.tau_dissp_52(M, J_e, J_v, qd, 10.0) if with_dissipation else np.zeros(n)
    h_ctrl = rnea(arm, q, qd, np.zeros(n))  # (12) with h~ = h

    def law(qdd):
        return t_eff + h_ctrl + laws.tau_add(M, J_e, J_v, a_v, imp_v, dX_v, dXd_v, Xdd_dv, qdd) + t_can + t_d

    def r(qdd):
        return M @ qdd + h - law(qdd) - J_e.T @ F_e - J_v.T @ F_v

    r0 = r(np.zeros(n))
    A = np.column_stack([r(e) - r0 for e in np.eye(n)])
    qdd, *_ = np.linalg.lstsq(A, -r0, rcond=None)
    data = dict(M=M, J_e=J_e, a_e=a_e, J_v=J_v, a_v=a_v, imp_e=imp_e, imp_v=imp_v, dX_e=dX_e,
                dXd_e=dXd_e, Xdd_de=Xdd_de, F_e=F_e, dX_v=dX_v, dXd_v=dXd_v, Xdd_dv=Xdd_dv,
                F_v=F_v, A=A, r=r, scale=np.abs(r0).max() + np.abs(h).max())
    return qdd, data


def end_effector_residual(qdd, d):
    imp = d["imp_e"]
    dXdd = d["J_e"] @ qdd + d["a_e"] - d["Xdd_de"]
    return imp.M @ dXdd + imp.B @ d["dXd_e"] + imp.K @ d["dX_e"] - d["F_e"]


def virtual_residuals(qdd, d):
    """((50), (7)) residuals at qdd."""
    dXdd_v = d["J_v"] @ qdd + d["a_v"] - d["Xdd_dv"]
    imp = d["imp_v"]
    r50 = laws.residual_50(d["M"], d["J_e"], d["J_v"], imp, dXdd_v, d["dXd_v"], d["dX_v"], d["F_v"])
    r7 = imp.M @ dXdd_v + imp.B @ d["dXd_v"] + imp.K @ d["dX_v"] - d["F_v"]
    return r50, r7


REDUNDANT_CASES = [(6, 2, [(3, MID)]), (6, 3, [(3, MID)]), (6, 2, [(2, MID), (4, MID)]),
                   (5, 2, [(2, MID)]), (4, 2, [(2, 0.1)])]


@pytest.mark.parametrize("n,l,points", REDUNDANT_CASES,
                         ids=[f"N{n}-l{l}-nv{len(p)}" for n, l, p in REDUNDANT_CASES])
def test_48_46_closed_loop_gives_50_and_6(n, l, points):
    rng = np.random.default_rng(50 + 7 * n + l)
    arm = Arm.table1(n, gravity_mps2=9.81, friction_Nms=0.2)
    for _ in range(5):
        q, qd = sample_q(rng, arm, l, points), rng.normal(size=n)
        qdd, d = closed_loop_second_approach(arm, q, qd, l, points, rng)
        J_c = np.vstack([d["J_v"], d["J_e"]])
        assert laws.rank(J_c) == J_c.shape[0]  # redundant case (J_c full row rank)
        # The loop closes: plant and law agree at qdd (lstsq found an exact solution).
        assert rel(d["r"](qdd), d["scale"]) < TOL
        # The loop leaves exactly the internal motion null(J_c) undetermined.
        assert laws.rank(d["A"]) == laws.rank(J_c)
        F_scale = 1 + np.abs(d["F_e"]).max() + np.abs(d["F_v"]).max() + np.abs(qdd).max()
        for x in (qdd, qdd + np.linalg.svd(J_c)[2][J_c.shape[0]:].T @ rng.normal(size=n - J_c.shape[0])):
            assert rel(d["r"](x), d["scale"] * (1 + np.abs(x).max())) < TOL
            assert rel(end_effector_residual(x, d), F_scale) < TOL  # (6)
            r50, r7 = virtual_residuals(x, d)
            assert rel(r50, F_scale) < TOL  # (50)
            assert rel(r7, F_scale) < TOL  # (7): exact in the redundant case (Theorem 1)
        # The check can fail: an acceleration off the solution set violates (7).
        delta = np.linalg.pinv(d["J_v"]) @ rng.normal(size=d["J_v"].shape[0])
        change = d["imp_v"].M @ d["J_v"] @ delta
        assert rel(virtual_residuals(qdd + delta, d)[1], np.abs(change).max()) > 0.5


def test_48_46_singular_case_keeps_6_but_not_7():
    """Middle of link 4, l = 3 (Figs. 8, 9): the end-effector impedance (6) still holds; the
    virtual end-point meets (50) but not its full target (7)."""
    rng = np.random.default_rng(89)
    arm = Arm.table1(6)
    for _ in range(5):
        q, qd = sample_q(rng, arm, 3, [(4, MID)]), rng.normal(size=6)
        qdd, d = closed_loop_second_approach(arm, q, qd, 3, [(4, MID)], rng)
        J_c = np.vstack([d["J_v"], d["J_e"]])
        assert laws.rank(J_c) == 5
        assert rel(d["r"](qdd), d["scale"]) < TOL
        F_scale = 1 + np.abs(d["F_e"]).max() + np.abs(d["F_v"]).max() + np.abs(qdd).max()
        assert rel(end_effector_residual(qdd, d), F_scale) < TOL
        r50, r7 = virtual_residuals(qdd, d)
        assert rel(r50, F_scale) < TOL
        assert rel(r7, F_scale) > 1e-3
