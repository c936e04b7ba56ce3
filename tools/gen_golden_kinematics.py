#!/usr/bin/env python3
"""Write golden vectors of planar point kinematics from the float64 reference (mpic_ref.arm).

Run by the build (tests/cpp/CMakeLists.txt) into the build tree; never committed:
    python tools/gen_golden_kinematics.py --out build/host/golden/kinematics.csv

One CSV row per case: an arm with N = 2..6 random links, a random state (q, qd), a point on
link k at distance s from joint k (s = 0, s = the link length, and a random s in between).
Per-joint columns are padded with 0 beyond N. Floats are written with repr(), which
round-trips float64 exactly. The same seed always gives the same file.

Columns (SI units, world frame, angles in rad):
    n, k, s_m, length_m_1..6, q_rad_1..6, qd_radps_1..6,
    x_m, y_m, phi_rad,                        point_pose
    jac_x_1..6, jac_y_1..6, jac_phi_1..6,     point_jacobian, rows x [m/rad], y, phi [rad/rad]
    jdqd_x_mps2, jdqd_y_mps2, jdqd_phi_radps2 point_jdot_qdot
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))  # tools/, for mpic_ref
from mpic_ref.arm import MAX_JOINTS, MIN_JOINTS, Arm, Link  # noqa: E402
import golden_csv  # noqa: E402  (tools/ is on sys.path, as for mpic_ref)

SEED = 20240521  # fixed: the golden file is deterministic
STATES_PER_N = 12  # random arms/states per joint count
LENGTH_RANGE_M = (0.05, 0.8)  # link lengths [m]
MASS_RANGE_KG = (0.1, 5.0)  # link masses [kg] (not used by kinematics, needed by Link)
INERTIA_RANGE_KGM2 = (0.001, 0.5)  # link inertias about the centre of mass [kg m^2]
Q_RANGE_RAD = (-np.pi, np.pi)  # joint angles [rad]
QD_RANGE_RADPS = (-3.0, 3.0)  # joint velocities [rad/s]

AXES = ("x", "y", "phi")


def header() -> list[str]:
    per_joint = lambda name: [f"{name}_{j}" for j in range(1, MAX_JOINTS + 1)]  # noqa: E731
    return (["n", "k", "s_m"] + per_joint("length_m") + per_joint("q_rad")
            + per_joint("qd_radps") + ["x_m", "y_m", "phi_rad"]
            + [c for a in AXES for c in per_joint(f"jac_{a}")]
            + ["jdqd_x_mps2", "jdqd_y_mps2", "jdqd_phi_radps2"])


def random_arm(rng: np.random.Generator, n: int) -> Arm:
    links = []
    for _ in range(n):
        length_m = rng.uniform(*LENGTH_RANGE_M)
        links.append(Link(length_m=length_m, mass_kg=rng.uniform(*MASS_RANGE_KG),
                          com_m=rng.uniform(0.0, length_m),
                          inertia_kgm2=rng.uniform(*INERTIA_RANGE_KGM2)))
    return Arm(links=tuple(links))


def padded(values, width: int = MAX_JOINTS) -> list[float]:
    values = [float(v) for v in values]
    return values + [0.0] * (width - len(values))


def cases(rng: np.random.Generator):
    for n in range(MIN_JOINTS, MAX_JOINTS + 1):
        for _ in range(STATES_PER_N):
            arm = random_arm(rng, n)
            q = rng.uniform(*Q_RANGE_RAD, size=n)
            qd = rng.uniform(*QD_RANGE_RADPS, size=n)
            for k in range(1, n + 1):
                length_m = arm.links[k - 1].length_m
                for s in (0.0, length_m, rng.uniform(0.0, length_m)):
                    pose = arm.point_pose(q, k, s)
                    jac = arm.point_jacobian(q, k, s)
                    jdqd = arm.point_jdot_qdot(q, qd, k, s)
                    yield ([n, k, float(s)] + padded(l.length_m for l in arm.links)
                           + padded(q) + padded(qd) + [float(v) for v in pose]
                           + [v for row in jac for v in padded(row)]
                           + [float(v) for v in jdqd])


def main(argv: list[str] | None = None) -> int:
    return golden_csv.main("gen_golden_kinematics", __doc__.splitlines()[0], header, cases, SEED, argv)


if __name__ == "__main__":
    sys.exit(main())
