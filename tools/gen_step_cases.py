#!/usr/bin/env python3
"""Write the C++ header of the control-step benchmark cases from the float64 reference.

Run by the build (firmware/bench/CMakeLists.txt) into the build tree of every preset (host and
cross); never committed:
    python tools/gen_step_cases.py --out build/cortex-m4/generated/mpic/bench/step_cases.hpp

For each of the seven scenarios (tools/mpic_ref/scenarios.py) the header has
  * config_<name>(Config&): the controller configuration, field by field, exactly the values
    the host tools use (the configuration record mpic_ref.ctl_config.from_scenario at 1 kHz,
    which the C ABI's struct and the LCM message encode too), written as hexadecimal double
    literals (exact);
  * kStates_<name>[kStates]: the probe input states, as doubles (t [s], q [rad], qd [rad/s],
    F_e, F_v in the points' task axes). The C++ bench converts them to the controller's Sample
    (control::convert, the C ABI's conversion) once, before the measured step: the step itself
    sees only raw fixed-point words;
  * per state the status bits the step must raise (expect_set) and must not (expect_clear);
and the X-macro MPIC_STEP_CASES(X) listing X(name, joints, virtual_points, law).

States per scenario (kStates = 4), the last two being the edge cases of data independence:
  0 trajectory  the reference closed loop (sim.simulate, 1 kHz, the scenario's step forces) at
                t = 0.1 s: expect no SATURATED and no NEAR_SINGULAR;
  1 perturbed   the closed loop at t = 0.2 s with q + U(-0.1, 0.1) rad, qd + U(-1, 1) rad/s,
                forces + U(-2, 2) (accuracy.py's perturbation): the same expectation;
  2 singular    the straight arm q = 0 (the end-effector Jacobian loses its x row: rank 2 of 3,
                polar: 1 of 2), qd of state 0, t = 2.5 s (after the circle's tf = 2 s: the
                quintic's clamped branch): expect NEAR_SINGULAR;
  3 saturating  q of state 0, every qd = +25 rad/s (link rates up to 150 rad/s: their squares
                leave the Q19 range) and forces of +-100 N: expect SATURATED.
The same seed always gives the same file.

With --shapes it writes the same header for the shape cases instead (CMake target
mpic_shape_cases_header, into the build tree's generated_shapes/; the shape image of
`./tools/mpic target count --shapes`): one case per controller size N = 2..6, NV = 0..min(2,
N - 1) and law (conventional, first, second), named n<N>v<NV>_<law>, on Table I links with
the six-joint scenarios' targets and posture (shape_scenario()); the same four states, except
that the singular state is not required to raise NEAR_SINGULAR (with fewer joints the straight
arm can keep every task axis the rank caps leave).
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))  # tools/, for mpic_ref
from mpic_ref import controller as ctl  # noqa: E402
from mpic_ref import ctl_config, firmware, scenarios, sim, tasks  # noqa: E402
from mpic_ref.arm import Arm  # noqa: E402

SEED = 20240801  # fixed: the generated header is deterministic
RATE_HZ = sim.DEFAULT_RATE_HZ  # the host tools' rate (probe, accuracy, sim --engine firmware)
SIM_DURATION_S = 0.2  # reference closed loop long enough for the two trajectory states
TRAJECTORY_T_S = 0.1  # state 0
PERTURBED_T_S = 0.2  # state 1
# accuracy.py's perturbation ranges
Q_PERTURB_RAD = 0.1
QD_PERTURB_RADPS = 1.0
F_PERTURB = 2.0
SINGULAR_T_S = 2.5  # state 2: past the circle's tf = 2 s
SATURATING_QD_RADPS = 25.0  # state 3: every joint
SATURATING_F = 100.0  # state 3: |F| per axis, alternating signs (Force is Q22: +-128)

STATES_PER_SCENARIO = 4  # trajectory, perturbed, singular, saturating (kStates)
SHAPE_JOINTS = range(2, 7)  # N of the shape cases
SHAPE_LAWS = (scenarios.CONVENTIONAL, scenarios.FIRST, scenarios.SECOND)
MAX_JOINTS = firmware.MAX_JOINTS
MAX_VIRTUAL = firmware.MAX_VIRTUAL
POSE_DIM = firmware.POSE_DIM

ENUMS = {  # int fields of the configuration record that are enums of mpic::control
    "law": ("Law", {0: "kConventional", 1: "kFirst", 2: "kSecond"}),
    "coords": ("Coords", {0: "kCartesian", 1: "kPolar"}),
    "trajectory": ("TrajectoryKind", {0: "kHold", 1: "kPolarQuintic"}),
}
ERRORS_ALWAYS = (firmware.STATUS_CONFIG_REJECTED | firmware.STATUS_NOT_CONFIGURED
                 | firmware.STATUS_BAD_SAMPLE | firmware.STATUS_TORQUE_LIMIT
                 | firmware.STATUS_SLEW_LIMIT)
WELL = ERRORS_ALWAYS | firmware.STATUS_SATURATED | firmware.STATUS_NEAR_SINGULAR


def cxx_double(x: float) -> str:
    x = float(x)
    if not np.isfinite(x):
        raise ValueError(f"non-finite value {x}")
    if x == 0.0:
        return "0.0"
    return f"{x.hex()} /* {x!r} */"


def config_assignments(obj, path: str, num_virtual: int):
    """`c.<path> = value;` lines for every non-zero field of a configuration record
    (ctl_config.Config, its PointConfigs and their tuples), and the enums of the points in use,
    zero or not; the rest stays Config{}'s zero. The record's fields are the C++ Config's."""
    if dataclasses.is_dataclass(obj):
        for f in dataclasses.fields(obj):
            yield from config_assignments(getattr(obj, f.name), f"{path}.{f.name}" if path else f.name,
                                          num_virtual)
    elif isinstance(obj, tuple):
        if path == "virtual_points":
            for i in range(num_virtual):
                yield from config_assignments(obj[i], f"{path}[{i}]", num_virtual)
            for i in range(num_virtual, len(obj)):  # unused: must be all zero
                if list(config_assignments(obj[i], f"{path}[{i}]", num_virtual)):
                    raise ValueError(f"{path}[{i}] is unused but not zero")
            return
        for i in range(len(obj)):
            yield from config_assignments(obj[i], f"{path}[{i}]", num_virtual)
    elif isinstance(obj, int):
        field = path.rsplit(".", 1)[-1]
        unused_point = path.startswith("virtual_points[") and int(path[15]) >= num_virtual
        if obj == 0 and (field not in ENUMS or unused_point):
            return
        if field in ENUMS:
            type_name, names = ENUMS[field]
            yield f"c.{path} = control::{type_name}::{names[obj]};"
        else:
            yield f"c.{path} = {obj};"
    elif isinstance(obj, float):
        if obj != 0.0:
            yield f"c.{path} = {cxx_double(obj)};"
    else:
        raise TypeError(f"{path}: unexpected field type {type(obj).__name__}")


def padded(values, width: int) -> list[float]:
    values = [float(v) for v in np.asarray(values, float).ravel()]
    if len(values) > width:
        raise ValueError(f"{len(values)} values for {width} slots")
    return values + [0.0] * (width - len(values))


def split_forces(sc: scenarios.Scenario, FE, FV) -> tuple[list[float], list[list[float]]]:
    """F_e padded to 3, F_v per virtual point padded to 3 (scenario dims), MAX_VIRTUAL rows."""
    f_e = padded(FE, POSE_DIM)
    f_v = [[0.0] * POSE_DIM for _ in range(MAX_VIRTUAL)]
    off = 0
    FV = np.asarray(FV, float).ravel()
    for j, vp in enumerate(sc.virtual_points):
        d = vp.point.dim
        f_v[j] = padded(FV[off:off + d], POSE_DIM)
        off += d
    return f_e, f_v


def shape_scenario(n: int, nv: int, law: str) -> scenarios.Scenario:
    """The shape case (N, NV, law): Table I links, the six-joint scenarios' posture (its first N
    angles), end-effector target, forces and virtual end-point target; virtual end-point 1 at
    the middle of link ceil(N / 2) (fig7's link 3 for N = 6), 2 at the far end of link N - 1."""
    six = scenarios.get("fig7")
    imp = six.end_effector.impedance
    ee = dataclasses.replace(six.end_effector, point=dataclasses.replace(six.end_effector.point, link=n))
    links = [(n + 1) // 2, n - 1][:nv]
    s_m = [scenarios.LINK_LENGTH_M / 2, scenarios.LINK_LENGTH_M][:nv]
    vps = tuple(ctl.PointTarget(tasks.TaskPoint(link=k, s_m=s, dim=3), imp) for k, s in zip(links, s_m))
    return scenarios.Scenario(
        name=f"n{n}v{nv}_{law}", title=f"shape N = {n}, NV = {nv}, {law} law", law=law,
        arm=Arm.table1(n), q0=six.q0[:n], end_effector=ee, virtual_points=vps, F_e=six.F_e,
        F_v=tuple(six.F_v) * nv)


def shape_scenarios() -> dict[str, scenarios.Scenario]:
    """Every shape case, by name, N then NV then law."""
    out = {}
    for n in SHAPE_JOINTS:
        for nv in range(0, min(MAX_VIRTUAL, n - 1) + 1):
            for law in SHAPE_LAWS:
                sc = shape_scenario(n, nv, law)
                out[sc.name] = sc
    return out


def scenario_states(index: int, sc: scenarios.Scenario, singular_flag: bool = True) -> list[dict]:
    run = sim.simulate(sc, rate_hz=RATE_HZ, duration_s=SIM_DURATION_S)
    if run.diverged:
        raise RuntimeError(f"{sc.name}: the reference run diverged")
    rng = np.random.default_rng([SEED, index])
    n = sc.arm.n
    F_e, F_v = np.asarray(sc.F_e, float), np.asarray(sc.F_v, float)
    i0 = int(round(TRAJECTORY_T_S * RATE_HZ))
    i1 = int(round(PERTURBED_T_S * RATE_HZ))
    states = []

    def add(name, t, q, qd, fe, fv, expect_set, expect_clear, what):
        f_e, f_v = split_forces(sc, fe, fv)
        states.append({"name": name, "t": float(t), "q": padded(q, MAX_JOINTS),
                       "qd": padded(qd, MAX_JOINTS), "f_e": f_e, "f_v": f_v,
                       "set": expect_set, "clear": expect_clear, "what": what})

    add("trajectory", run.t[i0], run.q[i0], run.qd[i0], F_e, F_v, 0, WELL,
        f"reference closed loop at t = {run.t[i0]:g} s")
    q1 = run.q[i1] + rng.uniform(-Q_PERTURB_RAD, Q_PERTURB_RAD, n)
    qd1 = run.qd[i1] + rng.uniform(-QD_PERTURB_RADPS, QD_PERTURB_RADPS, n)
    fe1 = F_e + rng.uniform(-F_PERTURB, F_PERTURB, F_e.size)
    fv1 = F_v + rng.uniform(-F_PERTURB, F_PERTURB, F_v.size)
    add("perturbed", run.t[i1], q1, qd1, fe1, fv1, 0, WELL,
        f"closed loop at t = {run.t[i1]:g} s, perturbed")
    add("singular", SINGULAR_T_S, np.zeros(n), run.qd[i0], F_e, F_v,
        firmware.STATUS_NEAR_SINGULAR if singular_flag else 0, ERRORS_ALWAYS, "straight arm q = 0")
    sign = lambda m: np.array([(-1.0) ** k for k in range(m)])  # noqa: E731
    add("saturating", run.t[i0], run.q[i0], np.full(n, SATURATING_QD_RADPS),
        SATURATING_F * sign(F_e.size), SATURATING_F * sign(F_v.size),
        firmware.STATUS_SATURATED, ERRORS_ALWAYS,
        f"qd = {SATURATING_QD_RADPS:g} rad/s on every joint, |F| = {SATURATING_F:g}")
    assert len(states) == STATES_PER_SCENARIO
    return states


def cxx_list(values) -> str:
    return "{" + ", ".join(cxx_double(v) for v in values) + "}"


def header_text(shapes: bool = False) -> str:
    lines = [
        "// Generated by tools/gen_step_cases.py from the float64 reference (tools/mpic_ref:",
        "// scenarios.py, sim.py, firmware.make_config). Do not edit; the build regenerates it.",
        "#pragma once",
        "",
        "#include <cstdint>",
        "",
        '#include "mpic/control/config.hpp"',
        "",
        "namespace mpic::bench::step_cases {",
        "",
        f"/// Probe states per scenario (0 trajectory, 1 perturbed, 2 singular, 3 saturating).",
        f"inline constexpr int kStates = {STATES_PER_SCENARIO};",
        f"inline constexpr int kMaxJoints = {MAX_JOINTS};",
        f"inline constexpr int kMaxVirtual = {MAX_VIRTUAL};",
        f"inline constexpr int kPoseDim = {POSE_DIM};",
        f"/// The control rate of the configurations [Hz] (the host tools' default).",
        f"inline constexpr double kRateHz = {cxx_double(RATE_HZ)};",
        "",
        "/// One probe state in SI units (converted to the controller's Sample before the step).",
        "struct StateInput {",
        "  const char* name;",
        "  double t_s;",
        "  double q_rad[kMaxJoints];",
        "  double qd_radps[kMaxJoints];",
        "  double f_e[kPoseDim];               ///< end-effector force, task axes",
        "  double f_v[kMaxVirtual][kPoseDim];  ///< virtual end-point forces, task axes",
        "  std::uint32_t expect_set;    ///< status bits the step must raise",
        "  std::uint32_t expect_clear;  ///< status bits it must not raise",
        "};",
        "",
    ]
    cases = []
    chosen = shape_scenarios() if shapes else scenarios.SCENARIOS
    for index, (name, sc) in enumerate(chosen.items()):
        cfg = ctl_config.from_scenario(sc, RATE_HZ)
        nv = len(sc.virtual_points)
        cases.append((name, sc.arm.n, nv, sc.law))
        lines.append(f"// {sc.title}")
        lines.append(f"inline void config_{name}(control::Config& c) {{")
        lines.append("  c = control::Config{};")
        lines += [f"  {a}" for a in config_assignments(cfg, "", nv)]
        lines.append("}")
        lines.append("")
        lines.append(f"inline constexpr StateInput kStates_{name}[kStates] = {{")
        for st in scenario_states(index, sc, singular_flag=not shapes):
            lines.append(f"    // {st['name']}: {st['what']}")
            lines.append(f'    {{"{st["name"]}", {cxx_double(st["t"])},')
            lines.append(f"     {cxx_list(st['q'])},")
            lines.append(f"     {cxx_list(st['qd'])},")
            lines.append(f"     {cxx_list(st['f_e'])},")
            lines.append("     {" + ", ".join(cxx_list(r) for r in st["f_v"]) + "},")
            lines.append(f"     0x{st['set']:x}u, 0x{st['clear']:x}u}},")
        lines.append("};")
        lines.append("")
    order = "shape_scenarios()'s" if shapes else "scenarios.py's"
    lines.append(f"/// X(name, joints, virtual end-points, law) for every {'case' if shapes else 'scenario'}, "
                 f"in {order} order.")
    lines.append("#define MPIC_STEP_CASES(X) \\")
    for i, (name, n, nv, law) in enumerate(cases):
        end = " \\" if i + 1 < len(cases) else ""
        lines.append(f'  X({name}, {n}, {nv}, "{law}"){end}')
    lines.append("")
    pairs = list(dict.fromkeys((n, nv) for _, n, nv, _ in cases))
    lines.append("/// X(joints, virtual end-points) for every controller size of MPIC_STEP_CASES, once each.")
    lines.append("#define MPIC_STEP_CONTROLLERS(X) \\")
    for i, (n, nv) in enumerate(pairs):
        end = " \\" if i + 1 < len(pairs) else ""
        lines.append(f"  X({n}, {nv}){end}")
    lines.append("")
    lines.append("}  // namespace mpic::bench::step_cases")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", required=True, type=Path, help="header to write")
    parser.add_argument("--shapes", action="store_true",
                        help="the shape cases (every N, NV and law) instead of the scenarios")
    args = parser.parse_args(argv)
    text = header_text(args.shapes)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_name(args.out.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, args.out)
    what = f"{len(shape_scenarios())} shape cases" if args.shapes else f"{len(scenarios.SCENARIOS)} scenarios"
    print(f"gen_step_cases: {what} -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
