"""The plant simulator (host_sim/plant, `mpic_plant`) against the float64 reference.

  * dynamics: M(q), h(q, qd) and qdd of random arms (N = 2..6, gravity, friction) and states
    from `mpic_plant --eval-dynamics` against tools/mpic_ref/arm.py;
  * integration: `mpic_plant --open-loop` (RK4 with sub-steps, torque held per period, the
    scenario's forces through the point Jacobians) against sim.simulate under the same torque
    table, over 0.2 s;
  * run-spec errors name the field.

The executable is build/host/host_sim/plant/mpic_plant (`./tools/mpic build`), or $MPIC_PLANT_EXE.
Without it these tests fail with the message that says how to build it; they are never skipped.
"""
from __future__ import annotations

import dataclasses
import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

from mpic_ref import arm as arm_mod
from mpic_ref import scenarios, sim

REPO = Path(__file__).resolve().parents[2]
PLANT = Path(os.environ.get("MPIC_PLANT_EXE", REPO / "build/host/host_sim/plant/mpic_plant"))
DYN_RTOL = 1e-12     # relative to the largest entry of the reference quantity
TRAJ_TOL = 1e-10     # [rad], [rad/s] relative to the largest |q|, |qd| of the run (>= 1)
RK_DURATION_S = 0.2
RATE_HZ = 1000.0


def plant(*args: str | Path, check: bool = True) -> subprocess.CompletedProcess:
    assert PLANT.is_file(), f"{PLANT} not found: build it with ./tools/mpic build (or set MPIC_PLANT_EXE)"
    r = subprocess.run([str(PLANT), *map(str, args)], capture_output=True, text=True, timeout=60)
    if check:
        assert r.returncode == 0, r.stderr
    return r


def random_arm(rng: np.random.Generator, n: int) -> arm_mod.Arm:
    links = []
    for _ in range(n):
        L = rng.uniform(0.2, 0.6)
        links.append(arm_mod.Link(length_m=L, mass_kg=rng.uniform(0.5, 4.0),
                                  com_m=rng.uniform(0.0, L), inertia_kgm2=rng.uniform(0.0, 0.4)))
    return arm_mod.Arm(links=tuple(links), gravity_mps2=float(rng.choice([0.0, 9.81])),
                       friction_Nms=tuple(rng.uniform(0.0, 0.5, n)))


def test_dynamics_match_reference(tmp_path):
    rng = np.random.default_rng(20261213)
    cases = []
    for n in range(arm_mod.MIN_JOINTS, arm_mod.MAX_JOINTS + 1):
        for _ in range(8):
            a = random_arm(rng, n)
            q, qd, tau = rng.uniform(-np.pi, np.pi, n), rng.uniform(-3, 3, n), rng.uniform(-20, 20, n)
            cases.append((a, q, qd, tau))
    rows = []
    for a, q, qd, tau in cases:
        p = [a.n, *[l.length_m for l in a.links], *[l.com_m for l in a.links],
             *[l.mass_kg for l in a.links], *[l.inertia_kgm2 for l in a.links],
             *a.friction_Nms, a.gravity_mps2, *q, *qd, *tau]
        rows.append(",".join(repr(float(x)) for x in p))
    (tmp_path / "in.csv").write_text("# n, L, c, m, I, b, g, q, qd, tau\n" + "\n".join(rows) + "\n")
    plant("--eval-dynamics", tmp_path / "in.csv", tmp_path / "out.csv")
    out = [np.array([float(x) for x in line.split(",")])
           for line in (tmp_path / "out.csv").read_text().splitlines()]
    assert len(out) == len(cases)
    worst = 0.0
    for (a, q, qd, tau), got in zip(cases, out):
        n = a.n
        M_ref, h_ref = a.dynamics(q, qd)
        qdd_ref = a.forward_dynamics(q, qd, tau)
        M, h, qdd = got[:n * n].reshape(n, n), got[n * n:n * n + n], got[n * n + n:]
        for name, x, ref in (("M", M, M_ref), ("h", h, h_ref), ("qdd", qdd, qdd_ref)):
            err = np.max(np.abs(x - ref)) / max(np.max(np.abs(ref)), 1e-300)
            worst = max(worst, err)
            assert err <= DYN_RTOL, f"N={n} {name}: relative error {err:.3g}"
    print(f"worst relative error of M, h, qdd: {worst:.3g}")


def spec_of(sc: scenarios.Scenario, duration_s: float, **extra) -> dict:
    a = sc.arm
    pts = [sc.end_effector.point] + [vp.point for vp in sc.virtual_points]
    forces = []
    if np.any(sc.F_e):
        forces.append({"profile": "step", "t0_s": 0.0, "point": 0,
                       "wrench": [float(x) for x in (list(sc.F_e) + [0.0] * 3)[:3]]})
    i = 0
    for j, p in enumerate(pts[1:], start=1):
        w = [float(x) for x in sc.F_v[i:i + p.dim]]
        i += p.dim
        if any(w):
            forces.append({"profile": "step", "t0_s": 0.0, "point": j, "wrench": (w + [0.0] * 3)[:3]})
    spec = {
        "arm": {"length_m": [l.length_m for l in a.links], "com_m": [l.com_m for l in a.links],
                "mass_kg": [l.mass_kg for l in a.links], "inertia_kgm2": [l.inertia_kgm2 for l in a.links],
                "friction_Nms": [float(b) for b in a.friction_Nms], "gravity_mps2": a.gravity_mps2},
        "q0_rad": [float(x) for x in sc.q0], "rate_hz": RATE_HZ, "duration_s": duration_s,
        "substeps": sim.DEFAULT_SUBSTEPS,
        "points": [{"link": int(p.link), "s_m": float(p.s_m)} for p in pts],
        "forces": forces, "lcm_url": "memq://",
    }
    spec.update(extra)
    return spec


def read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    lines = path.read_text().splitlines()
    return lines[0].split(","), np.array([[float(x) for x in l.split(",")] for l in lines[1:]])


@pytest.mark.parametrize("name,gravity,friction", [("fig7", 0.0, 0.0), ("fig11", 0.0, 0.0),
                                                   ("fig5", 9.81, 0.3)])
def test_open_loop_rk4_matches_reference_sim(tmp_path, name, gravity, friction):
    sc = scenarios.get(name)
    n = sc.arm.n
    sc = dataclasses.replace(sc, arm=dataclasses.replace(
        sc.arm, gravity_mps2=gravity, friction_Nms=(friction,) * n))
    steps = int(round(RK_DURATION_S * RATE_HZ)) + 1
    rng = np.random.default_rng(7)
    # A smooth open-loop torque table (plus a little noise), held per control period.
    t = np.arange(steps) / RATE_HZ
    taus = (np.sin(2 * np.pi * np.outer(t, rng.uniform(1, 5, n)) + rng.uniform(0, 6, n))
            * rng.uniform(0.5, 3.0, n) + rng.normal(0, 0.1, (steps, n)))
    ref = sim.simulate(sc, rate_hz=RATE_HZ, duration_s=RK_DURATION_S,
                       control=lambda tk, q, qd, fe, fv: taus[int(round(tk * RATE_HZ))])
    assert not ref.diverged and ref.t.size == steps
    (tmp_path / "spec.json").write_text(json.dumps(spec_of(sc, RK_DURATION_S)))
    np.savetxt(tmp_path / "tau.csv", taus, delimiter=",", fmt="%.17g")
    plant("--open-loop", tmp_path / "spec.json", tmp_path / "tau.csv", tmp_path / "out.csv")
    cols, got = read_csv(tmp_path / "out.csv")
    assert cols[:1 + 3 * n] == (["t_s"] + [f"q{i}_rad" for i in range(1, n + 1)]
                                + [f"qd{i}_radps" for i in range(1, n + 1)]
                                + [f"tau{i}_Nm" for i in range(1, n + 1)])
    assert got.shape[0] == steps
    np.testing.assert_allclose(got[:, 0], ref.t, rtol=0, atol=1e-12)
    q, qd = got[:, 1:1 + n], got[:, 1 + n:1 + 2 * n]
    eq = np.max(np.abs(q - ref.q)) / max(1.0, np.max(np.abs(ref.q)))
    eqd = np.max(np.abs(qd - ref.qd)) / max(1.0, np.max(np.abs(ref.qd)))
    moved = np.max(np.abs(ref.q[-1] - ref.q[0]))
    print(f"{name}: moved {moved:.3g} rad; trajectory error q {eq:.3g}, qd {eqd:.3g}")
    assert moved > 1e-3  # the arm did move: the comparison means something
    assert eq <= TRAJ_TOL and eqd <= TRAJ_TOL


BASE = spec_of(scenarios.get("fig7"), 0.01)


def bad(**changes) -> dict:
    s = json.loads(json.dumps(BASE))
    for path, value in changes.items():
        node = s
        keys = path.split("__")
        for k in keys[:-1]:
            node = node[int(k)] if k.isdigit() else node[k]
        last = keys[-1]
        if value is KeyError:
            del node[last]
        elif last.isdigit():
            node[int(last)] = value
        else:
            node[last] = value
    return s


@pytest.mark.parametrize("spec,field", [
    (bad(rate_hz=-5), "spec.rate_hz"),
    (bad(arm__mass_kg=[3.0] * 5), "spec.arm.mass_kg"),
    (bad(arm__com_m=[0.2] * 5 + [0.5]), "spec.arm.com_m[5]"),
    (bad(q0_rad=KeyError), "spec.q0_rad"),
    (bad(points__1__link=7), "spec.points[1].link"),
    (bad(points__0__s_m=0.9), "spec.points[0].s_m"),
    (bad(forces__0__profile="sine"), "spec.forces[0].profile"),
    (bad(forces__0__point=5), "spec.forces[0].point"),
    (bad(mode="fast"), "spec.mode"),
    (bad(sensors={"velocity": "magic"}), "spec.sensors.velocity"),
    (bad(substeps=0), "spec.substeps"),
    (bad(rate_hzz=1000), "spec.rate_hzz"),
])
def test_bad_spec_names_the_field(tmp_path, spec, field):
    (tmp_path / "spec.json").write_text(json.dumps(spec))
    r = plant("--check-spec", tmp_path / "spec.json", check=False)
    assert r.returncode == 2, r.stderr
    assert field in r.stderr, r.stderr


def test_good_spec_and_bad_json(tmp_path):
    (tmp_path / "spec.json").write_text(json.dumps(BASE))
    r = plant("--check-spec", tmp_path / "spec.json")
    assert "6 joints, 11 states at 1000 Hz, lockstep" in r.stdout
    (tmp_path / "broken.json").write_text("{\"arm\": [")
    r = plant("--check-spec", tmp_path / "broken.json", check=False)
    assert r.returncode == 2 and "not valid JSON" in r.stderr
    r = plant(tmp_path / "spec.json", "--lcm-url", "memq://", "--mode", "sometimes", check=False)
    assert r.returncode == 2 and "--mode" in r.stderr
    # Simulated periods are the one-process fault runs' (mpic_hil --faults), not this process's.
    (tmp_path / "sim.json").write_text(json.dumps(bad(mode="simulated")))
    r = plant(tmp_path / "sim.json", "--lcm-url", "memq://", check=False)
    assert r.returncode == 2 and 'spec.mode: "simulated" runs in one process' in r.stderr
