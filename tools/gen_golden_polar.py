#!/usr/bin/env python3
"""Write golden vectors of polar task coordinates from the float64 reference (mpic_ref.tasks).

Run by the build (tests/cpp/CMakeLists.txt) into the build tree; never committed:
    python tools/gen_golden_polar.py --out build/host/golden/polar.csv

One CSV row per case: an arm with N = 2..6 random links, a random state (q, qd), a point on a
random link k at a random distance s from joint k, and a random centre c with |p - c| at least
MIN_RADIUS_M; the polar coordinates (phi, r) of the point about c, their Jacobian and Jdot qd
(tasks.polar_map). Per-joint columns are padded with 0 beyond N. Floats are written with
repr(), which round-trips float64 exactly. The same seed always gives the same file.

Columns (SI units, world frame, angles in rad):
    n, k, s_m, length_m_1..6, q_rad_1..6, qd_radps_1..6, center_x_m, center_y_m,
    phi_rad, r_m, jac_phi_1..6 [rad/rad], jac_r_1..6 [m/rad],
    jdqd_phi_radps2, jdqd_r_mps2
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))  # tools/, for mpic_ref
from mpic_ref.arm import MAX_JOINTS, MIN_JOINTS  # noqa: E402
from mpic_ref.tasks import POLAR, TaskPoint  # noqa: E402
from gen_golden_kinematics import random_arm, padded  # noqa: E402
import golden_csv  # noqa: E402  (tools/ is on sys.path, as for mpic_ref)

SEED = 20241214  # fixed: the golden file is deterministic
CASES_PER_N = 60  # random arms/states/points/centres per joint count
CENTER_RANGE_M = (-1.0, 1.0)  # centre coordinates [m]
MIN_RADIUS_M = 0.3  # closest point to the centre in the file [m] (keeps |J_phi| within Q25)
Q_RANGE_RAD = (-np.pi, np.pi)  # joint angles [rad]
QD_RANGE_RADPS = (-3.0, 3.0)  # joint velocities [rad/s]


def header() -> list[str]:
    per_joint = lambda name: [f"{name}_{j}" for j in range(1, MAX_JOINTS + 1)]  # noqa: E731
    return (["n", "k", "s_m"] + per_joint("length_m") + per_joint("q_rad")
            + per_joint("qd_radps") + ["center_x_m", "center_y_m", "phi_rad", "r_m"]
            + per_joint("jac_phi") + per_joint("jac_r") + ["jdqd_phi_radps2", "jdqd_r_mps2"])


def cases(rng: np.random.Generator):
    for n in range(MIN_JOINTS, MAX_JOINTS + 1):
        written = 0
        while written < CASES_PER_N:
            arm = random_arm(rng, n)
            q = rng.uniform(*Q_RANGE_RAD, size=n)
            qd = rng.uniform(*QD_RANGE_RADPS, size=n)
            k = int(rng.integers(1, n + 1))
            s = float(rng.uniform(0.0, arm.links[k - 1].length_m))
            c = rng.uniform(*CENTER_RANGE_M, size=2)
            p = arm.point_pose(q, k, s)[:2]
            if np.hypot(*(p - c)) < MIN_RADIUS_M:
                continue
            tp = TaskPoint(link=k, s_m=s, dim=2, coords=POLAR, center_m=(float(c[0]), float(c[1])))
            X, J, a = tp.evaluate(arm, q, qd)
            written += 1
            yield ([n, k, s] + padded(l.length_m for l in arm.links) + padded(q) + padded(qd)
                   + [float(c[0]), float(c[1]), float(X[0]), float(X[1])]
                   + padded(J[0]) + padded(J[1]) + [float(a[0]), float(a[1])])


def main(argv: list[str] | None = None) -> int:
    return golden_csv.main("gen_golden_polar", __doc__.splitlines()[0], header, cases, SEED, argv)


if __name__ == "__main__":
    sys.exit(main())
