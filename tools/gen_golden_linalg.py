#!/usr/bin/env python3
"""Write golden vectors of the linear-algebra kernels from the float64 reference (mpic_ref).

Run by the build (tests/cpp/CMakeLists.txt) into the build tree; never committed:
    python tools/gen_golden_linalg.py --out build/host/golden/linalg.txt

Inputs are what the MPIC laws meet (tools/mpic_ref/laws.py, controller.py): mass matrices
M(q) of the Table I arm (N = 2..6) and of a heavier six-joint arm (link inertias up to 20 kg m^2),
Jacobians J_e (end-effector), J_v (virtual end-point), J_c = [J_v; J_e] and three-point
stacks (9 x 6) at the scenarios' start postures q0, at random states, and at near-singular
ones (nearly straight arms, the fig8/fig9 point in the middle of link 4); then the products
(J M^-1 J^T, J^T Lambda J, M M', M qdd, J^T F, J^T J), SPD solves M X = B, symmetric inverses
Lambda = (J M^-1 J^T)^-1 (l = 2, 3) and pseudo-inverses, undamped and damped, each in float64.
The same seed always gives the same file.

Format (line-oriented text; floats with repr(), which round-trips float64 exactly):
    case <family> <kind> <label> [key=value ...]
    <name> <rows> <cols> <v11> <v12> ... <v_rows,cols>     (row-major), one line per matrix
    end
Families and their matrices:
    product  A, B, C = A B                       kind: JMiJt, MM, Mqdd, JtF
    congr    A, S, C = A^T S A                   kind: JtLamJ (A = J, S = Lambda)
    gram     A, C = A^T A                        kind: JctJc, J9tJ9
    spd      M, B, X = M^-1 B                    B = [J_e^T | tau], N x 4; key cond
    syminv   S, Sinv = S^-1                      S = J M^-1 J^T, 2 x 2 or 3 x 3; key cond
    pinv     A, P = A^+ (singular values <= RANK_TOL are zero), sigma (1 x min(R, C), sorted
             descending); keys rank, cond (of the kept part), tol
    dpinv    A, P = damped pseudo-inverse V diag(s / (s^2 + lambda^2)) U^T over s > RANK_TOL,
             sigma; keys rank, damping (lambda), tol
Every case has the key `cond` (2-norm condition number of the matrix inverted, of the kept
part for pinv; inf if singular; 1 for products) and `well` (1 if cond <= WELL_CONDITIONED_MAX:
the SNR bars of the tests apply to those).
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))  # tools/, for mpic_ref
from mpic_ref import scenarios  # noqa: E402
from mpic_ref.arm import MAX_JOINTS, MIN_JOINTS, Arm, Link  # noqa: E402

SEED = 20240607  # fixed: the golden file is deterministic
RANDOM_STATES_PER_ARM = 10  # random joint states per arm
Q_RANGE_RAD = (-np.pi, np.pi)  # random joint angles [rad]; every q is reachable (no limits)
TAU_RANGE_NM = (-50.0, 50.0)  # random right-hand side torques [Nm]
F_RANGE = (-20.0, 20.0)  # random task forces [N, N, Nm]
QDD_RANGE_RADPS2 = (-20.0, 20.0)  # random joint accelerations [rad/s^2]
# Rank threshold on singular values of the Jacobians (absolute, units of J: m and rad/rad),
# the one the C++ tests pass to pinv(): far above the fixed-point noise floor (~1e-7) and far
# below the smallest singular value met along the scenarios (0.14).
RANK_TOL = 1e-3
# Singular values within this factor of RANK_TOL make the rank ambiguous: such states are
# skipped (a test would then check the rounding of the threshold, not the kernel).
RANK_MARGIN = 4.0
DAMPINGS = (0.01, 0.1)  # Tikhonov lambda of the damped cases [units of J]
WELL_CONDITIONED_MAX = 1e3  # cond <= this: "well-conditioned", the SNR bars apply
PRODUCT_COND = 1.0  # products have no conditioning: their cases are all "well"
# Bends of nearly straight arms [rad]: 3e-2..1e-2 leave J_e ill-conditioned (cond up to
# ~1e3, smallest singular value a few RANK_TOL), 1e-3 makes S = J M^-1 J^T nearly singular
# (cond ~1e6), 1e-6 drops a rank of J_e (sigma ~1e-7 << RANK_TOL).
STRAIGHT_BENDS_RAD = (3e-2, 1e-2, 1e-3, 1e-6)

# A heavier six-joint arm: Table I geometry, a heavy base (link inertias up to 20 kg m^2) and
# lighter links outward, as a real arm; its M reaches ~75 kg m^2 (Table I's ~34).
HEAVY_LINKS = tuple(Link(length_m=0.4, mass_kg=m, com_m=0.2, inertia_kgm2=i)
                    for m, i in ((10.0, 20.0), (8.0, 10.0), (6.0, 5.0), (4.0, 2.0),
                                 (3.0, 1.0), (2.0, 0.5)))


def arms() -> list[tuple[str, Arm]]:
    out = [(f"table1_{n}", Arm.table1(n)) for n in range(MIN_JOINTS, MAX_JOINTS + 1)]
    out.append(("heavy_6", Arm(links=HEAVY_LINKS)))
    return out


def virtual_point(arm: Arm) -> tuple[int, float]:
    """The virtual end-point of the scenarios: middle of link 3 (six joints), far end of link
    2 (three joints); for other N the middle of link N - 1."""
    n = arm.n
    k = 3 if n == 6 else (2 if n == 3 else max(1, n - 1))
    L = arm.links[k - 1].length_m
    return k, (L if n == 3 else L / 2)


def states(rng: np.random.Generator, name: str, arm: Arm):
    """(label, q) pairs: scenario start postures, random states, nearly straight arms."""
    n = arm.n
    for sc in scenarios.SCENARIOS.values():
        if sc.arm.n == n and name.startswith("table1"):
            yield f"q0_{sc.name}", np.array(sc.q0)
    if n == 6:
        yield "q0_six", np.array(scenarios.Q0_SIX)
    for i in range(RANDOM_STATES_PER_ARM):
        yield f"random{i}", rng.uniform(*Q_RANGE_RAD, size=n)
    for bend in STRAIGHT_BENDS_RAD:
        q = np.full(n, bend)
        q[0] = rng.uniform(*Q_RANGE_RAD)
        yield f"straight{bend:g}", q


def sigma_ok(s: np.ndarray) -> bool:
    """No singular value within RANK_MARGIN of RANK_TOL (the rank is unambiguous)."""
    return not np.any((s > RANK_TOL / RANK_MARGIN) & (s < RANK_TOL * RANK_MARGIN))


def pinv_parts(A: np.ndarray, lam: float = 0.0):
    """(P, rank, cond, sigma) of the (damped) pseudo-inverse with the absolute RANK_TOL."""
    U, s, Vt = np.linalg.svd(A, full_matrices=False)
    keep = s > RANK_TOL
    g = s[keep] / (s[keep] ** 2 + lam ** 2)
    P = (Vt[keep].T * g) @ U[:, keep].T
    rank = int(keep.sum())
    cond = float(s[keep].max() / s[keep].min()) if rank else float("inf")
    return P, rank, cond, s


class Writer:
    def __init__(self, f):
        self.f = f
        self.cases = 0

    def case(self, family: str, kind: str, label: str, mats: dict[str, np.ndarray],
             cond: float, **keys) -> None:
        well = int(np.isfinite(cond) and cond <= WELL_CONDITIONED_MAX)
        kv = " ".join(f"{k}={v!r}" if isinstance(v, float) else f"{k}={v}"
                      for k, v in dict(cond=float(cond), well=well, **keys).items())
        self.f.write(f"case {family} {kind} {label} {kv}\n")
        for name, m in mats.items():
            m = np.atleast_2d(np.asarray(m, dtype=float))
            vals = " ".join(repr(float(v)) for v in m.ravel())
            self.f.write(f"{name} {m.shape[0]} {m.shape[1]} {vals}\n")
        self.f.write("end\n")
        self.cases += 1


def cond2(A: np.ndarray) -> float:
    s = np.linalg.svd(A, compute_uv=False)
    return float(s.max() / s.min()) if s.min() > 0 else float("inf")


def write_state(w: Writer, rng: np.random.Generator, arm_name: str, arm: Arm, label: str,
                q: np.ndarray) -> None:
    n = arm.n
    tag = f"{arm_name}:{label}"
    M = arm.mass_matrix(q)
    Minv = np.linalg.inv(M)
    J_e = arm.point_jacobian(q, n, arm.links[-1].length_m)
    kv, sv = virtual_point(arm)
    J_v = arm.point_jacobian(q, kv, sv)
    J_c = np.vstack([J_v, J_e])

    tasks = tuple(l for l in (2, 3) if l <= n)  # l > n would make J M^-1 J^T singular

    # Products met by the laws.
    for l in tasks:
        J = J_e[:l]
        w.case("product", "JMiJt", tag, {"A": J, "B": Minv @ J.T, "C": J @ Minv @ J.T},
               PRODUCT_COND, l=l)
    qdd = rng.uniform(*QDD_RANGE_RADPS2, size=(n, 1))
    w.case("product", "Mqdd", tag, {"A": M, "B": qdd, "C": M @ qdd}, PRODUCT_COND)
    F = rng.uniform(*F_RANGE, size=(3, 1))
    w.case("product", "JtF", tag, {"A": J_e.T, "B": F, "C": J_e.T @ F}, PRODUCT_COND)
    M2 = arm.mass_matrix(rng.uniform(*Q_RANGE_RAD, size=n))
    w.case("product", "MM", tag, {"A": M, "B": M2, "C": M @ M2}, PRODUCT_COND)

    # Symmetric products and the operational-space inertia.
    for l in tasks:
        J = J_e[:l]
        S = J @ Minv @ J.T
        s = np.linalg.svd(S, compute_uv=False)
        c = float(s.max() / s.min()) if s.min() > 0 else float("inf")
        w.case("syminv", f"Lambda{l}", tag, {"S": S, "Sinv": np.linalg.inv(S)}, c, l=l)
        if c <= WELL_CONDITIONED_MAX:  # Lambda itself is then well defined
            Lam = np.linalg.inv(S)
            w.case("congr", "JtLamJ", tag, {"A": J, "S": Lam, "C": J.T @ Lam @ J}, c, l=l)
    w.case("gram", "JctJc", tag, {"A": J_c, "C": J_c.T @ J_c}, PRODUCT_COND)

    # SPD solve M X = [J_e^T | tau].
    tau = rng.uniform(*TAU_RANGE_NM, size=(n, 1))
    B = np.hstack([J_e.T, tau])
    w.case("spd", "M", tag, {"M": M, "B": B, "X": np.linalg.solve(M, B)}, cond2(M))

    # Pseudo-inverses: J_e (3 x N and 2 x N), J_c (6 x N), three points (9 x 6).
    mats = {"Je3": J_e, "Je2": J_e[:2], "Jc": J_c}
    if n == 6:
        mats["J9"] = np.vstack([arm.point_jacobian(q, 2, 0.2), arm.point_jacobian(q, 4, 0.2), J_e])
        # Two points on the last link and the tip: rank 3 whatever q (rows of points on one
        # link differ by multiples of the phi row).
        mats["J9link6"] = np.vstack([arm.point_jacobian(q, 6, 0.1), arm.point_jacobian(q, 6, 0.3),
                                     J_e])
    for kind, A in mats.items():
        P, rank, cond, s = pinv_parts(A)
        if not sigma_ok(s):
            continue
        w.case("pinv", kind, tag, {"A": A, "P": P, "sigma": s[None, :]}, cond, rank=rank,
               tol=RANK_TOL)
        for lam in DAMPINGS:
            Pd, rank_d, _, _ = pinv_parts(A, lam)
            w.case("dpinv", kind, tag, {"A": A, "P": Pd, "sigma": s[None, :]}, cond, rank=rank_d,
                   tol=RANK_TOL, damping=lam)
    if n == 6:
        w.case("gram", "J9tJ9", tag, {"A": mats["J9"], "C": mats["J9"].T @ mats["J9"]},
               PRODUCT_COND)


def write_singular_scenarios(w: Writer) -> None:
    """fig8/fig9: the virtual end-point in the middle of link 4 at Q0_SIX, J_c of rank 5."""
    arm = Arm.table1(6)
    q = np.array(scenarios.Q0_SIX)
    J_e = arm.point_jacobian(q, 6, 0.4)
    J_v = arm.point_jacobian(q, 4, 0.2)
    J_c = np.vstack([J_v, J_e])
    P, rank, cond, s = pinv_parts(J_c)
    assert rank == 5, f"fig8 J_c should have rank 5, has {rank} (sigma {s})"
    w.case("pinv", "Jc", "table1_6:q0_fig8_link4", {"A": J_c, "P": P, "sigma": s[None, :]},
           cond, rank=rank, tol=RANK_TOL)
    for lam in DAMPINGS:
        Pd, rank_d, _, _ = pinv_parts(J_c, lam)
        w.case("dpinv", "Jc", "table1_6:q0_fig8_link4", {"A": J_c, "P": Pd, "sigma": s[None, :]},
               cond, rank=rank_d, tol=RANK_TOL, damping=lam)


def write_synthetic(w: Writer, rng: np.random.Generator) -> None:
    """SPD matrices of chosen conditioning (6 x 6), and singular / indefinite ones for the
    pivot floor."""
    for cond in (1e1, 1e2, 1e3, 1e5, 1e7):
        Q, _ = np.linalg.qr(rng.standard_normal((6, 6)))
        eig = np.geomspace(10.0, 10.0 / cond, 6)  # [kg m^2], largest 10
        M = (Q * eig) @ Q.T
        M = 0.5 * (M + M.T)
        B = rng.uniform(-1.0, 1.0, size=(6, 4))
        w.case("spd", "synthetic", f"cond{cond:g}", {"M": M, "B": B, "X": np.linalg.solve(M, B)},
               cond2(M))
    # Positive semi-definite of rank 3 (J^T J), and indefinite: not positive definite.
    arm = Arm.table1(6)
    J = arm.point_jacobian(rng.uniform(*Q_RANGE_RAD, size=6), 6, 0.4)
    B = rng.uniform(-1.0, 1.0, size=(6, 4))
    w.case("spd", "semidefinite", "JtJ", {"M": J.T @ J, "B": B, "X": np.zeros((6, 4))},
           float("inf"))
    D = np.diag([4.0, 3.0, -1.0, 2.0, 1.0, 5.0])
    w.case("spd", "indefinite", "diag", {"M": D, "B": B, "X": np.zeros((6, 4))}, float("inf"))
    # Symmetric 3 x 3 / 2 x 2: ill-conditioned and exactly singular.
    for l in (2, 3):
        for cond in (1e2, 1e4, 1e6):
            Q, _ = np.linalg.qr(rng.standard_normal((l, l)))
            S = (Q * np.geomspace(2.0, 2.0 / cond, l)) @ Q.T
            S = 0.5 * (S + S.T)
            w.case("syminv", "synthetic", f"l{l}_cond{cond:g}", {"S": S, "Sinv": np.linalg.inv(S)},
                   cond2(S), l=l)
        v = rng.standard_normal((l, 1))
        S = v @ v.T
        w.case("syminv", "singular", f"l{l}_rank1", {"S": S, "Sinv": np.zeros((l, l))},
               float("inf"), l=l)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, type=Path, help="text file to write")
    args = parser.parse_args(argv)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_name(args.out.name + ".tmp")
    rng = np.random.default_rng(SEED)
    with tmp.open("w") as f:
        f.write("# golden vectors of the linear-algebra kernels: tools/gen_golden_linalg.py\n")
        w = Writer(f)
        for arm_name, arm in arms():
            for label, q in states(rng, arm_name, arm):
                write_state(w, rng, arm_name, arm, label, q)
        write_singular_scenarios(w)
        write_synthetic(w, rng)
    os.replace(tmp, args.out)  # atomic: a failed run never leaves a half-written golden file
    print(f"gen_golden_linalg: {w.cases} cases -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
