#!/usr/bin/env python3
"""Write golden vectors of planar arm dynamics M(q), h(q, qd) from the float64 reference (mpic_ref.arm).

Run by the build (tests/cpp/CMakeLists.txt) into the build tree; never committed:
    python tools/gen_golden_dynamics.py --out build/host/golden/dynamics.csv

One CSV row per case: for every N = 2..6, the paper's Table I arm and random arms, each with
gravity off and on and viscous friction off and on, at random states (q, qd). Per-joint
columns are padded with 0 beyond N; M is written row-major as a 6 x 6 block padded with 0.
Floats are written with repr(), which round-trips float64 exactly. The same seed always gives
the same file.

Columns (SI units, angles in rad):
    n, table1 (1: Table I links, 0: random), gravity_mps2,
    length_m_1..6, com_m_1..6, mass_kg_1..6, inertia_kgm2_1..6, friction_Nms_1..6,
    q_rad_1..6, qd_radps_1..6,
    M_1_1..M_6_6 [kg m^2] (row-major), h_Nm_1..6
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))  # tools/, for mpic_ref
from mpic_ref.arm import MAX_JOINTS, MIN_JOINTS, TABLE_I_LINK, Arm, Link  # noqa: E402
import golden_csv  # noqa: E402  (tools/ is on sys.path, as for mpic_ref)

SEED = 20241213  # fixed: the golden file is deterministic
STATES_PER_ARM = 6  # random states per arm configuration
RANDOM_ARMS_PER_N = 2  # random link sets per joint count (plus Table I)
LENGTH_RANGE_M = (0.05, 0.8)  # link lengths [m]
MASS_RANGE_KG = (0.1, 5.0)  # link masses [kg]
INERTIA_RANGE_KGM2 = (0.001, 0.5)  # link inertias about the centre of mass [kg m^2]
FRICTION_RANGE_NMS = (0.05, 2.0)  # viscous joint friction when on [N m s/rad]
GRAVITY_MPS2 = 9.81  # gravity when on [m/s^2]
Q_RANGE_RAD = (-np.pi, np.pi)  # joint angles [rad]
QD_RANGE_RADPS = (-4.0, 4.0)  # joint velocities [rad/s] (link rates up to 24 rad/s at N = 6)

PER_JOINT = ("length_m", "com_m", "mass_kg", "inertia_kgm2", "friction_Nms", "q_rad", "qd_radps")


def header() -> list[str]:
    cols = ["n", "table1", "gravity_mps2"]
    for name in PER_JOINT:
        cols += [f"{name}_{j}" for j in range(1, MAX_JOINTS + 1)]
    cols += [f"M_{i}_{j}" for i in range(1, MAX_JOINTS + 1) for j in range(1, MAX_JOINTS + 1)]
    cols += [f"h_Nm_{j}" for j in range(1, MAX_JOINTS + 1)]
    return cols


def random_links(rng: np.random.Generator, n: int) -> tuple[Link, ...]:
    links = []
    for _ in range(n):
        length_m = rng.uniform(*LENGTH_RANGE_M)
        links.append(Link(length_m=length_m, mass_kg=rng.uniform(*MASS_RANGE_KG),
                          com_m=rng.uniform(0.0, length_m),
                          inertia_kgm2=rng.uniform(*INERTIA_RANGE_KGM2)))
    return tuple(links)


def padded(values, width: int = MAX_JOINTS) -> list[float]:
    values = [float(v) for v in values]
    return values + [0.0] * (width - len(values))


def cases(rng: np.random.Generator):
    for n in range(MIN_JOINTS, MAX_JOINTS + 1):
        link_sets = [(1, (TABLE_I_LINK,) * n)]
        link_sets += [(0, random_links(rng, n)) for _ in range(RANDOM_ARMS_PER_N)]
        for table1, links in link_sets:
            for gravity_mps2 in (0.0, GRAVITY_MPS2):
                for friction_on in (False, True):
                    friction = (tuple(rng.uniform(*FRICTION_RANGE_NMS, size=n)) if friction_on
                                else (0.0,) * n)
                    arm = Arm(links=links, gravity_mps2=gravity_mps2, friction_Nms=friction)
                    for _ in range(STATES_PER_ARM):
                        q = rng.uniform(*Q_RANGE_RAD, size=n)
                        qd = rng.uniform(*QD_RANGE_RADPS, size=n)
                        M, h = arm.dynamics(q, qd)
                        Mp = np.zeros((MAX_JOINTS, MAX_JOINTS))
                        Mp[:n, :n] = M
                        yield ([n, table1, float(gravity_mps2)]
                               + padded(l.length_m for l in links) + padded(l.com_m for l in links)
                               + padded(l.mass_kg for l in links)
                               + padded(l.inertia_kgm2 for l in links) + padded(friction)
                               + padded(q) + padded(qd)
                               + [float(v) for v in Mp.ravel()] + padded(h))


def main(argv: list[str] | None = None) -> int:
    return golden_csv.main("gen_golden_dynamics", __doc__.splitlines()[0], header, cases, SEED, argv)


if __name__ == "__main__":
    sys.exit(main())
