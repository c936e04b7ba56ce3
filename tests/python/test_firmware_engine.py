"""The firmware engine's Python side: the ctypes mirror of host/ctl_abi/mpic_ctl.h, the
configuration of a scenario, `probe`, `accuracy` and `sim --engine firmware`.

Two kinds of test:
  * against the header and a stand-in library compiled here (MOCK_SOURCE: it implements the
    C ABI with a torque formula that is easy to recompute), so the marshalling is checked
    whatever the state of the C++ controller;
  * against the real library, build/host/host/ctl_abi/libmpic_ctl.so (`./tools/mpic build`):
    torque agreement with the reference and closed-loop runs. Without the library these fail
    with the message that says how to build it; they are never skipped.
"""
from __future__ import annotations

import csv
import ctypes
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mpic_ref import accuracy, cli, engines, firmware, metrics, runio, scenarios, sim
from mpic_ref.controller import Controller, ControllerConfig
from mpic_ref.tasks import POLAR, PolarQuintic

REPO = Path(__file__).resolve().parents[2]
HEADER_DIR = REPO / "host" / "ctl_abi"
ALL = list(scenarios.SCENARIOS)
# Agreement of the probe's firmware torques with the reference: the accuracy bars; the double
# build is not specified: 160 dB leaves it room for a different but equivalent formulation.
PROBE_BARS_DB = {"fixed": 80.0, "float": 120.0, "double": 160.0}


def _compiler() -> str:
    for cc in ("cc", "c++", "gcc", "g++"):
        if shutil.which(cc):
            return cc
    raise AssertionError("no C compiler (cc/c++): `./tools/mpic setup` installs g++")


def _compile(src: Path, out: Path, *flags: str) -> None:
    cmd = [_compiler(), *flags, f"-I{HEADER_DIR}", str(src), "-o", str(out)]
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 0, f"{' '.join(cmd)}\n{r.stderr}"


def _cli(*args, env=None, cwd=REPO):
    e = dict(os.environ, PYTHONPATH=str(REPO / "tools"), **(env or {}))
    return subprocess.run([sys.executable, "-m", "mpic_ref.cli", *args], cwd=cwd, env=e,
                          capture_output=True, text=True)


# ---------------------------------------------------------------------------------- layout
def _c_layout_program() -> str:
    """C that prints sizeof / offsetof / member size of every struct field the mirror has."""
    lines = ['#include <stddef.h>', '#include <stdio.h>', '#include "mpic_ctl.h"', 'int main(void) {']
    for cname, py in (("mpic_ctl_point", firmware.MpicCtlPoint), ("mpic_ctl_config", firmware.MpicCtlConfig),
                      ("mpic_ctl_sample", firmware.MpicCtlSample), ("mpic_ctl_command", firmware.MpicCtlCommand)):
        lines.append(f'printf("sizeof {cname} %zu\\n", sizeof({cname}));')
        for field, _ in py._fields_:
            lines.append(f'printf("field {cname}.{field} %zu %zu\\n", offsetof({cname}, {field}), '
                         f'sizeof((({cname}*)0)->{field}));')
    consts = ["MPIC_CTL_MAX_JOINTS", "MPIC_CTL_MAX_VIRTUAL", "MPIC_CTL_POSE_DIM", "MPIC_CTL_MAX_TASK",
              "MPIC_CTL_FIXED", "MPIC_CTL_FLOAT", "MPIC_CTL_DOUBLE", "MPIC_CTL_CONVENTIONAL",
              "MPIC_CTL_FIRST", "MPIC_CTL_SECOND", "MPIC_CTL_CARTESIAN", "MPIC_CTL_POLAR",
              "MPIC_CTL_HOLD", "MPIC_CTL_POLAR_QUINTIC"]
    consts += [f"MPIC_CTL_STATUS_{n}" for n in firmware.STATUS_BITS]
    consts += [f"MPIC_CTL_{n}" for n in firmware.ERROR_CODES]
    for c in consts:
        lines.append(f'printf("const {c} %lld\\n", (long long)({c}));')
    lines += ["return 0;", "}"]
    return "\n".join(lines) + "\n"


def test_struct_layout_matches_the_header(tmp_path):
    src = tmp_path / "layout.c"
    src.write_text(_c_layout_program())
    exe = tmp_path / "layout"
    _compile(src, exe, "-std=c99", "-Wall", "-Werror")
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    structs = {"mpic_ctl_point": firmware.MpicCtlPoint, "mpic_ctl_config": firmware.MpicCtlConfig,
               "mpic_ctl_sample": firmware.MpicCtlSample, "mpic_ctl_command": firmware.MpicCtlCommand}
    consts = {"MPIC_CTL_MAX_JOINTS": firmware.MAX_JOINTS, "MPIC_CTL_MAX_VIRTUAL": firmware.MAX_VIRTUAL,
              "MPIC_CTL_POSE_DIM": firmware.POSE_DIM, "MPIC_CTL_MAX_TASK": firmware.MAX_TASK,
              "MPIC_CTL_HOLD": firmware.TRAJ_HOLD, "MPIC_CTL_POLAR_QUINTIC": firmware.TRAJ_POLAR_QUINTIC,
              "MPIC_CTL_CONVENTIONAL": 0, "MPIC_CTL_FIRST": 1, "MPIC_CTL_SECOND": 2,
              **{f"MPIC_CTL_{k.upper()}": v for k, v in firmware.SCALARS.items()},
              **{f"MPIC_CTL_{k.upper()}": v for k, v in firmware.COORDS.items()},
              **{f"MPIC_CTL_STATUS_{k}": v for k, v in firmware.STATUS_BITS.items()},
              **{f"MPIC_CTL_{k}": v for k, v in firmware.ERROR_CODES.items()}}
    assert firmware.LAWS == {"conventional": 0, "first": 1, "second": 2}
    seen = 0
    for line in out.splitlines():
        kind, name, *vals = line.split()
        if kind == "sizeof":
            assert ctypes.sizeof(structs[name]) == int(vals[0]), name
        elif kind == "field":
            sname, field = name.split(".")
            desc = getattr(structs[sname], field)
            assert (desc.offset, desc.size) == (int(vals[0]), int(vals[1])), name
        else:
            assert consts[name] == int(vals[0]), name
        seen += 1
    assert seen == 4 + sum(len(s._fields_) for s in structs.values()) + len(consts)
    # The numpy records evaluate_many passes are the same bytes.
    for dt, st in ((firmware.SAMPLE_DTYPE, firmware.MpicCtlSample),
                   (firmware.COMMAND_DTYPE, firmware.MpicCtlCommand)):
        assert dt.itemsize == ctypes.sizeof(st)
        for field, _ in st._fields_:
            assert dt.fields[field][1] == getattr(st, field).offset
            assert dt.fields[field][0].itemsize == getattr(st, field).size


# ---------------------------------------------------------------------------------- config
@pytest.mark.parametrize("name", ALL)
def test_config_marshalling(name):
    sc = scenarios.get(name)
    c = firmware.make_config(sc, 1000.0)
    arm, n = sc.arm, sc.arm.n
    assert c.num_joints == n and c.num_virtual == len(sc.virtual_points)
    for k in range(firmware.MAX_JOINTS):
        if k < n:
            link = arm.links[k]
            assert (c.length_m[k], c.com_m[k], c.mass_kg[k], c.inertia_kgm2[k]) == \
                (link.length_m, link.com_m, link.mass_kg, link.inertia_kgm2)
            assert c.friction_Nms[k] == arm.friction_Nms[k]
        else:
            assert c.length_m[k] == c.mass_kg[k] == c.friction_Nms[k] == 0.0
        assert c.tau_max_Nm[k] == c.slew_max_Nm_per_s[k] == 0.0
    assert c.gravity_mps2 == arm.gravity_mps2
    assert c.law == {"conventional": 0, "first": 1, "second": 2}[sc.law]
    assert c.rate_hz == 1000.0 and c.d_Nms == sc.d_Nms
    assert list(c.W_diag) == [0.0] * firmware.MAX_TASK
    # The reference's own targets (Controller.__init__): J_c order [v1; ...; e].
    ref = Controller(arm, sc.controller_config(1000.0), np.asarray(sc.q0))
    pts = [c.virtual_points[j] for j in range(len(sc.virtual_points))] + [c.end_effector]
    pts_py = list(sc.virtual_points) + [sc.end_effector]
    for p, pt, (_, _, traj) in zip(pts, pts_py, ref.targets):
        d = pt.point.dim
        assert (p.link, p.s_m, p.dim) == (pt.point.link, pt.point.s_m, d)
        assert p.coords == (1 if pt.point.coords == POLAR else 0)
        assert tuple(p.center_m) == tuple(pt.point.center_m)
        for f in ("M", "B", "K"):
            A = np.array([list(row) for row in getattr(p, f)])
            want = np.zeros((3, 3))
            want[:d, :d] = getattr(pt.impedance, f)
            assert np.array_equal(A, want), f
        if pt.trajectory is None:
            assert p.trajectory == firmware.TRAJ_HOLD
            assert np.array_equal(np.array(p.hold_X[:d]), traj(0.0)[0])
            assert list(p.hold_X[d:]) == [0.0] * (3 - d)
        else:
            assert isinstance(pt.trajectory, PolarQuintic)
            assert p.trajectory == firmware.TRAJ_POLAR_QUINTIC
            assert (p.quintic_r_m, p.quintic_tf_s, p.quintic_phi0_rad) == \
                (pt.trajectory.r_m, pt.trajectory.tf_s, pt.trajectory.phi0_rad)
            assert list(p.hold_X) == [0.0] * 3
    for j in range(len(sc.virtual_points), firmware.MAX_VIRTUAL):
        assert c.virtual_points[j].link == 0 and c.virtual_points[j].dim == 0


def test_config_weight_limits_and_rejections():
    sc = scenarios.get("fig6")
    W = np.diag([1.0, 2, 3, 4, 5, 6])
    cfg = ControllerConfig(law=sc.law, end_effector=sc.end_effector, virtual_points=sc.virtual_points,
                           d_Nms=sc.d_Nms, W=W, rate_hz=500.0)
    c = firmware.make_config(sc, 500.0, cfg, tau_max_Nm=50.0, slew_max_Nm_per_s=[1e4] * 6)
    assert list(c.W_diag) == [1.0, 2, 3, 4, 5, 6, 0, 0, 0]
    assert c.rate_hz == 500.0
    assert list(c.tau_max_Nm) == [50.0] * 6 and list(c.slew_max_Nm_per_s) == [1e4] * 6
    with pytest.raises(ValueError, match="diagonal"):
        firmware.make_config(sc, 500.0, ControllerConfig(
            law=sc.law, end_effector=sc.end_effector, virtual_points=sc.virtual_points,
            W=np.ones((6, 6))))
    with pytest.raises(ValueError, match="discrete"):
        firmware.make_config(sc, 1000.0, ControllerConfig(
            law=sc.law, end_effector=sc.end_effector, virtual_points=sc.virtual_points, discrete=False))
    with pytest.raises(ValueError, match="scalar"):
        firmware.FirmwareController(sc, 1000.0, "half")


# ---------------------------------------------------------------------------------- stand-in library
MOCK_SOURCE = r"""
#include <stdlib.h>
#include <string.h>
#include "mpic_ctl.h"
struct mpic_ctl { int32_t scalar, n, nv, configured; mpic_ctl_config cfg; double memory; };
static mpic_ctl_config last_config;
/* Calls of the ABI's evaluation entry points, and the states they were given. */
static long calls_step, calls_evaluate, calls_evaluate_many, states_evaluated;
long mock_calls(int which) {
  return which == 0 ? calls_step : which == 1 ? calls_evaluate : which == 2 ? calls_evaluate_many
                    : states_evaluated;
}
mpic_ctl* mpic_ctl_create(int32_t scalar, int32_t n, int32_t nv) {
  if (scalar < 0 || scalar > 2 || n < 2 || n > MPIC_CTL_MAX_JOINTS || nv < 0 || nv > MPIC_CTL_MAX_VIRTUAL)
    return NULL;
  mpic_ctl* c = calloc(1, sizeof *c);
  c->scalar = scalar; c->n = n; c->nv = nv;
  return c;
}
void mpic_ctl_destroy(mpic_ctl* c) { free(c); }
int32_t mpic_ctl_configure(mpic_ctl* c, const mpic_ctl_config* cfg) {
  last_config = *cfg;
  if (cfg->num_joints != c->n || cfg->num_virtual != c->nv) return MPIC_CTL_E_SIZE;
  if (!(cfg->rate_hz > 0)) return MPIC_CTL_E_RATE;
  c->cfg = *cfg; c->configured = 1;
  return MPIC_CTL_OK;
}
const mpic_ctl_config* mock_last_config(void) { return &last_config; }
static uint32_t eval(const mpic_ctl* c, const mpic_ctl_sample* s, mpic_ctl_command* o, double mem) {
  memset(o, 0, sizeof *o);
  if (!c->configured) return o->status = MPIC_CTL_STATUS_NOT_CONFIGURED;
  if (s->q_rad[0] != s->q_rad[0]) return o->status = MPIC_CTL_STATUS_BAD_SAMPLE;
  for (int k = 0; k < c->n; ++k)
    o->tau_Nm[k] = s->t_s + s->q_rad[k] + 10.0 * s->qd_radps[k] + 100.0 * s->f_e[k % 3]
                 + 1000.0 * s->f_v[k % 2][k % 3] + 1e4 * c->scalar + mem + 1e5 * c->cfg.length_m[k];
  o->status = s->q_rad[0] > 1.0 ? MPIC_CTL_STATUS_NEAR_SINGULAR : 0u;
  o->level_rank[0] = c->n; o->level_rank[1] = c->nv;
  return o->status;
}
uint32_t mpic_ctl_step(mpic_ctl* c, const mpic_ctl_sample* s, mpic_ctl_command* o) {
  ++calls_step; ++states_evaluated;
  uint32_t st = eval(c, s, o, c->memory); c->memory += 1.0; return st;
}
uint32_t mpic_ctl_evaluate(mpic_ctl* c, const mpic_ctl_sample* s, mpic_ctl_command* o) {
  ++calls_evaluate; ++states_evaluated;
  return eval(c, s, o, 0.0);
}
uint32_t mpic_ctl_evaluate_many(mpic_ctl* c, const mpic_ctl_sample* s, mpic_ctl_command* o, int32_t n) {
  ++calls_evaluate_many; states_evaluated += n;
  uint32_t st = 0;
  for (int32_t i = 0; i < n; ++i) st |= eval(c, s + i, o + i, 0.0);
  return st;
}
void mpic_ctl_reset(mpic_ctl* c) { c->memory = 0.0; }
const char* mpic_ctl_error_name(int32_t code) {
  switch (code) { case 0: return "ok"; case 1: return "size"; case 10: return "rate"; default: return "other"; }
}
int32_t mpic_ctl_config_detail(const mpic_ctl* c, char* buf, int32_t size) {
  (void)c;
  if (buf != 0 && size > 0) buf[0] = 0;  /* the stand-in has no envelope */
  return 0;
}
int32_t mpic_ctl_first_saturated_stage(mpic_ctl* c, const mpic_ctl_sample* s, mpic_ctl_command* o) {
  eval(c, s, o, 0.0);
  return c->scalar == 0 ? 0 : -1;  /* the stand-in never saturates */
}
const char* mpic_ctl_stage_name(int32_t stage) { return stage == 0 ? "none" : "unknown"; }
"""


@pytest.fixture(scope="module")
def mock_lib(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("mock_ctl")
    src = d / "mock_ctl.c"
    src.write_text(MOCK_SOURCE)
    lib = d / "libmock_ctl.so"
    _compile(src, lib, "-std=c99", "-shared", "-fPIC", "-O1", "-Wall", "-Werror")
    return lib


def _mock_tau(sc, t, q, qd, fe, fv, scalar, mem=0.0):
    """MOCK_SOURCE's torque formula, with the ABI's zero padding of f_e and f_v."""
    f_e = np.zeros(3)
    f_e[: len(fe)] = fe
    f_v = np.zeros((2, 3))
    off = 0
    for j, vp in enumerate(sc.virtual_points):
        f_v[j, : vp.point.dim] = fv[off:off + vp.point.dim]
        off += vp.point.dim
    k = np.arange(sc.arm.n)
    L = np.array([l.length_m for l in sc.arm.links])
    return (t + np.asarray(q) + 10 * np.asarray(qd) + 100 * f_e[k % 3] + 1000 * f_v[k % 2, k % 3]
            + 1e4 * firmware.SCALARS[scalar] + mem + 1e5 * L)


@pytest.mark.parametrize("name", ["fig7", "fig12"])
@pytest.mark.parametrize("scalar", list(firmware.SCALARS))
def test_controller_marshalling_through_a_stand_in_library(mock_lib, name, scalar):
    sc = scenarios.get(name)
    n = sc.arm.n
    fw = firmware.FirmwareController(sc, 1000.0, scalar, lib_path=mock_lib)
    lib = firmware.load_library(mock_lib)
    lib.mock_last_config.restype = ctypes.POINTER(firmware.MpicCtlConfig)
    got = lib.mock_last_config().contents
    assert bytes(got) == bytes(fw.config)  # configure received our struct, byte for byte
    rng = np.random.default_rng(1)
    nfe, nfv = sc.end_effector.point.dim, sum(vp.point.dim for vp in sc.virtual_points)
    T = 257
    t = rng.uniform(0, 2, T)
    Q, QD = rng.uniform(-2, 2, (T, n)), rng.uniform(-3, 3, (T, n))
    FE, FV = rng.uniform(-5, 5, (T, nfe)), rng.uniform(-5, 5, (T, nfv))
    want = np.array([_mock_tau(sc, *s, scalar) for s in zip(t, Q, QD, FE, FV)])
    TAU, status = fw.evaluate_many(t, Q, QD, FE, FV)
    assert TAU.shape == (T, n) and status.shape == (T,) and status.dtype == np.uint32
    assert np.array_equal(TAU, want)
    assert np.array_equal(status, np.where(Q[:, 0] > 1, firmware.STATUS_NEAR_SINGULAR, 0))
    assert fw.last_status == int(np.bitwise_or.reduce(status))
    TAU0, _ = fw.evaluate_many(0.5, Q, QD, FE, FV)  # scalar t
    assert np.array_equal(TAU0[3], _mock_tau(sc, 0.5, Q[3], QD[3], FE[3], FV[3], scalar))
    for i in range(3):
        tau = fw.evaluate(t[i], Q[i], QD[i], FE[i], FV[i])
        assert np.array_equal(tau, want[i]) and tau.shape == (n,)
        assert fw.last_status == status[i] and fw.last_level_rank == (n, len(sc.virtual_points))
    # step carries memory (the stand-in adds its step count); reset forgets it.
    for m in range(3):
        assert np.array_equal(fw.step(t[0], Q[0], QD[0], FE[0], FV[0]), want[0] + m)
    fw.reset()
    ctrl = fw.control_fn(statuses := [])
    assert np.array_equal(ctrl(t[0], Q[0], QD[0], FE[0], FV[0]), want[0])
    assert statuses == [status[0]]
    with pytest.raises(ValueError, match="F_e"):
        fw.evaluate(0.0, Q[0], QD[0], np.zeros(nfe + 1), FV[0])
    fw.close()
    with pytest.raises(ValueError, match="closed"):
        fw.evaluate(0.0, Q[0], QD[0], FE[0], FV[0])


def test_evaluate_many_marshals_all_states_in_one_call(mock_lib, monkeypatch):
    """evaluate_many is vectorised: T states go to the library as one array, in one call of
    mpic_ctl_evaluate_many, with no per-state call into the library nor per-state filling of
    a sample in Python. (Counts, not wall-clock time: the benchmark measures speed.)"""
    sc = scenarios.get("fig7")
    fw = firmware.FirmwareController(sc, 1000.0, "fixed", lib_path=mock_lib)
    lib = firmware.load_library(mock_lib)
    lib.mock_calls.restype, lib.mock_calls.argtypes = ctypes.c_long, [ctypes.c_int]
    calls = lambda: [lib.mock_calls(i) for i in range(4)]  # noqa: E731  step, evaluate, many, states
    monkeypatch.setattr(fw, "_fill", lambda *a: pytest.fail("a state was marshalled on its own"))
    T = 20_000
    rng = np.random.default_rng(2)
    Q = np.asarray(sc.q0) + rng.uniform(-0.1, 0.1, (T, 6))
    QD, FE, FV = rng.uniform(-1, 1, (T, 6)), rng.uniform(-1, 1, (T, 3)), rng.uniform(-1, 1, (T, 3))
    before = calls()
    TAU, status = fw.evaluate_many(np.zeros(T), Q, QD, FE, FV)
    after = calls()
    assert [b - a for a, b in zip(before, after)] == [0, 0, 1, T]
    assert TAU.shape == (T, 6) and status.shape == (T,)
    assert np.array_equal(TAU[::997], np.array([_mock_tau(sc, 0.0, *x, "fixed") for x in
                                                zip(Q[::997], QD[::997], FE[::997], FV[::997])]))
    fw.close()


def test_configure_error_is_a_value_error_with_the_error_name(mock_lib):
    with pytest.raises(ValueError, match=r"rejected the configuration of fig7: rate \(code 10\)"):
        firmware.FirmwareController(scenarios.get("fig7"), -1.0, "fixed", lib_path=mock_lib)


def test_missing_library_says_how_to_build_it(tmp_path, monkeypatch):
    monkeypatch.setenv(firmware.LIB_ENV, str(tmp_path / "nope.so"))
    assert firmware.library_path() == tmp_path / "nope.so"
    with pytest.raises(firmware.FirmwareLibraryError, match=r"not found.*\n.*MPIC_CTL_LIB.*\n.*./tools/mpic build"):
        firmware.load_library()
    monkeypatch.delenv(firmware.LIB_ENV)
    assert firmware.library_path() == REPO / "build/host/host/ctl_abi/libmpic_ctl.so"


# ---------------------------------------------------------------------------------- probe
def _states(name, rows=6, seed=3):
    """A header and some rows around the scenario's start (as probe reads them)."""
    sc = scenarios.get(name)
    cols = runio.probe_columns(sc)
    rng = np.random.default_rng(seed)
    n = sc.arm.n
    base = np.concatenate([sc.q0, np.zeros(n), sc.F_e, sc.F_v])
    data = np.tile(base, (rows, 1))
    data[1:, :n] += rng.uniform(-0.1, 0.1, (rows - 1, n))
    data[1:, n:] += rng.uniform(-1, 1, (rows - 1, len(cols) - n))
    return cols, data


def _write_states(path, cols, data):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        w.writerows([[repr(float(x)) for x in r] for r in data])


def _read_tau(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], float)


def _reference_tau(name, t, data):
    sc = scenarios.get(name)
    n, de = sc.arm.n, sc.end_effector.point.dim
    c = Controller(sc.arm, sc.controller_config(1000.0), np.asarray(sc.q0))
    return np.array([c.evaluate(t, r[:n], r[n:2 * n], r[2 * n:2 * n + de], r[2 * n + de:]) for r in data])


def test_probe_columns():
    assert runio.probe_columns(scenarios.get("fig7")) == (
        [f"q{i}" for i in range(1, 7)] + [f"qd{i}" for i in range(1, 7)]
        + ["fe_x", "fe_y", "fe_phi", "fv1_x", "fv1_y", "fv1_phi"])
    assert runio.probe_columns(scenarios.get("fig12")) == \
        ["q1", "q2", "q3", "qd1", "qd2", "qd3", "fe_x", "fe_y", "fv1_x", "fv1_y"]


def test_probe_reference_engine_fig7(tmp_path):
    cols, data = _states("fig7")
    # any column order
    perm = np.random.default_rng(0).permutation(len(cols))
    _write_states(tmp_path / "in.csv", [cols[i] for i in perm], data[:, perm])
    r = _cli("probe", "--scenario", "fig7", "--engine", "reference", "--states", str(tmp_path / "in.csv"),
             "--out", str(tmp_path / "out" / "tau.csv"))
    assert r.returncode == 0, r.stderr
    header, tau = _read_tau(tmp_path / "out" / "tau.csv")
    assert header == [f"tau{i}" for i in range(1, 7)]
    assert np.array_equal(tau, _reference_tau("fig7", 0.0, data))  # repr floats: exact
    assert "6 states" in r.stdout
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["tau.csv"]


def test_probe_reference_engine_circle_at_a_time(tmp_path):
    cols, data = _states("fig12", rows=4)
    data[:, 6:8] = [0.3, -1.0]  # F_phi [N m], F_r [N]: the polar end-effector's task axes
    _write_states(tmp_path / "in.csv", cols, data)
    r = _cli("probe", "--scenario", "fig12", "--engine", "reference", "--states", "in.csv",
             "--out", "tau.csv", "--time", "0.7", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    _, tau = _read_tau(tmp_path / "tau.csv")
    assert np.array_equal(tau, _reference_tau("fig12", 0.7, data))
    assert not np.allclose(tau, _reference_tau("fig12", 0.0, data))


def test_probe_through_tools_mpic(tmp_path):
    cols, data = _states("fig7", rows=2)
    _write_states(tmp_path / "in.csv", cols, data)
    r = subprocess.run([str(REPO / "tools" / "mpic"), "probe", "--scenario", "fig7", "--engine",
                        "reference", "--states", "in.csv", "--out", "tau.csv"], cwd=tmp_path,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    assert np.array_equal(_read_tau(tmp_path / "tau.csv")[1], _reference_tau("fig7", 0.0, data))


def _bad(tmp_path, text, *extra, engine="reference"):
    (tmp_path / "in.csv").write_text(text)
    r = _cli("probe", "--scenario", "fig7", "--engine", engine, "--states", str(tmp_path / "in.csv"),
             "--out", str(tmp_path / "out.csv"), *extra)
    assert r.returncode == 2, r.stdout + r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in.csv"]  # no OUT, no temporary file
    return r.stderr


def _csv_text(cols, rows):
    return "\n".join([",".join(cols)] + [",".join(r) for r in rows]) + "\n"


GOOD_COLS, GOOD_DATA = _states("fig7", rows=3)
GOOD_ROWS = [[repr(float(x)) for x in r] for r in GOOD_DATA]


@pytest.mark.parametrize("engine", ["reference", "firmware"])
@pytest.mark.parametrize("case,want", [
    ("missing", "missing column(s) fv1_phi"),
    ("extra", "unexpected column(s) foo"),
    ("duplicate", "duplicate column(s) q1"),
    ("count", "line 3: 19 values, the header has 18 columns"),
    ("nan", "line 2, column qd3: not finite: 'nan'"),
    ("inf", "line 4, column fe_y: not finite: '-inf'"),
    ("text", "line 3, column q2: not a number: 'abc'"),
    ("empty", "is empty"),
    ("header_only", "no data rows"),
])
def test_probe_bad_input(tmp_path, engine, case, want):
    cols, rows = list(GOOD_COLS), [list(r) for r in GOOD_ROWS]
    if case == "missing":
        cols, rows = cols[:-1], [r[:-1] for r in rows]
    elif case == "extra":
        cols, rows = cols + ["foo"], [r + ["1"] for r in rows]
    elif case == "duplicate":
        cols[1] = "q1"
    elif case == "count":
        rows[1].append("0.5")
    elif case == "nan":
        rows[0][cols.index("qd3")] = "nan"
    elif case == "inf":
        rows[2][cols.index("fe_y")] = "-inf"
    elif case == "text":
        rows[1][cols.index("q2")] = "abc"
    text = "" if case == "empty" else _csv_text(cols, [] if case == "header_only" else rows)
    err = _bad(tmp_path, text, engine=engine)
    assert want in err and err.startswith("error: "), err
    if case in ("missing", "extra", "duplicate"):
        assert ",".join(GOOD_COLS) in err  # says what it takes


def test_probe_bad_arguments(tmp_path):
    good = _csv_text(GOOD_COLS, GOOD_ROWS)
    assert "--scalar applies to --engine firmware only" in _bad(tmp_path, good, "--scalar", "float")
    assert "must be finite" in _bad(tmp_path, good, "--time", "nan")
    r = _cli("probe", "--scenario", "fig7", "--engine", "reference", "--states", str(tmp_path / "none.csv"),
             "--out", str(tmp_path / "out.csv"))
    assert r.returncode == 2 and "cannot read" in r.stderr and not (tmp_path / "out.csv").exists()


def test_probe_firmware_without_library_says_how_to_build(tmp_path):
    (tmp_path / "in.csv").write_text(_csv_text(GOOD_COLS, GOOD_ROWS))
    r = _cli("probe", "--scenario", "fig7", "--engine", "firmware", "--states", str(tmp_path / "in.csv"),
             "--out", str(tmp_path / "out.csv"), env={firmware.LIB_ENV: str(tmp_path / "missing.so")})
    assert r.returncode == 2 and "./tools/mpic build" in r.stderr, r.stderr
    assert not (tmp_path / "out.csv").exists()


def test_probe_firmware_engine_runs_the_library(tmp_path, mock_lib):
    """--engine firmware calls the library named by MPIC_CTL_LIB (here the stand-in)."""
    (tmp_path / "in.csv").write_text(_csv_text(GOOD_COLS, GOOD_ROWS))
    r = _cli("probe", "--scenario", "fig7", "--engine", "firmware", "--scalar", "float", "--states",
             str(tmp_path / "in.csv"), "--out", str(tmp_path / "out.csv"), "--time", "0.25",
             env={firmware.LIB_ENV: str(mock_lib)})
    assert r.returncode == 0, r.stderr
    sc = scenarios.get("fig7")
    want = [_mock_tau(sc, 0.25, d[:6], d[6:12], d[12:15], d[15:], "float") for d in GOOD_DATA]
    assert np.array_equal(_read_tau(tmp_path / "out.csv")[1], np.array(want))
    assert "firmware (float)" in r.stdout and "firmware status:" in r.stdout


def test_probe_firmware_bad_sample_is_an_error(tmp_path, mock_lib, monkeypatch):
    sc = scenarios.get("fig7")
    monkeypatch.setattr(firmware, "DEFAULT_LIB", mock_lib)
    monkeypatch.delenv(firmware.LIB_ENV, raising=False)
    data = GOOD_DATA.copy()
    data[1, 0] = np.nan  # the stand-in flags BAD_SAMPLE (probe's own check would stop NaN first)
    with pytest.raises(runio.ProbeInputError, match="rejected 1 state.*BAD_SAMPLE.*data row 2"):
        engines.probe_torques(sc, "firmware", "fixed", 0.0, data)


@pytest.mark.parametrize("name", ["fig7", "fig12"])
@pytest.mark.parametrize("scalar", ["fixed", "float", "double"])
def test_probe_firmware_agrees_with_reference(tmp_path, name, scalar):
    """The real library (fails until build/host/host/ctl_abi/libmpic_ctl.so is built)."""
    cols, data = _states(name, rows=40)
    _write_states(tmp_path / "in.csv", cols, data)
    t = 0.0 if name == "fig7" else 0.6
    env = {k: v for k, v in os.environ.items() if k != firmware.LIB_ENV}
    r = subprocess.run([sys.executable, "-m", "mpic_ref.cli", "probe", "--scenario", name, "--engine",
                        "firmware", "--scalar", scalar, "--states", str(tmp_path / "in.csv"),
                        "--out", str(tmp_path / "out.csv"), "--time", str(t)],
                       cwd=REPO, env=dict(env, PYTHONPATH=str(REPO / "tools")), capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    header, tau = _read_tau(tmp_path / "out.csv")
    ref = _reference_tau(name, t, data)
    assert header == [f"tau{i}" for i in range(1, scenarios.get(name).arm.n + 1)]
    snr = 10 * np.log10(np.sum(ref**2) / max(np.sum((tau - ref) ** 2), 1e-300))
    assert snr >= PROBE_BARS_DB[scalar], f"{name} {scalar}: SNR {snr:.1f} dB"


# ---------------------------------------------------------------------------------- accuracy
def test_accuracy_states_follow_the_documented_sampling():
    sc = scenarios.get("fig12")
    run = sim.simulate(sc, duration_s=0.2)
    n = 53
    st = accuracy.sample_states(sc, run, n, np.random.default_rng([0, 6]))
    nb = st["n_base"]
    assert nb == 11 and st["Q"].shape == (n, 3) and st["FE"].shape == (n, 2) and st["FV"].shape == (n, 2)
    base = np.round(np.linspace(0, run.t.size - 1, nb)).astype(int)
    idx = base[np.arange(n) % nb]
    assert np.array_equal(st["t"], run.t[idx])
    assert np.array_equal(st["Q"][:nb], run.q[base]) and np.array_equal(st["QD"][:nb], run.qd[base])
    assert np.all(st["FE"][:nb] == sc.F_e) and np.all(st["FV"][:nb] == sc.F_v)
    dq, dqd = st["Q"][nb:] - run.q[idx[nb:]], st["QD"][nb:] - run.qd[idx[nb:]]
    assert np.all(np.abs(dq) <= 0.1) and np.all(np.abs(dqd) <= 1.0) and np.all(np.abs(dq) > 0)
    assert np.all(np.abs(st["FE"][nb:] - sc.F_e) <= 2.0) and np.all(np.abs(st["FV"][nb:] - sc.F_v) <= 2.0)
    again = accuracy.sample_states(sc, run, n, np.random.default_rng([0, 6]))
    assert all(np.array_equal(st[k], again[k]) for k in ("t", "Q", "QD", "FE", "FV"))


def test_accuracy_numbers():
    ref = np.array([[3.0, -4.0], [0.0, 0.0]])
    fw = ref + np.array([[0.0, 1e-3], [-2e-3, 0.0]])
    st = np.array([0, firmware.STATUS_NEAR_SINGULAR | firmware.STATUS_TORQUE_LIMIT], np.uint32)
    r = accuracy.compare(ref, fw, st)
    assert r["snr_db"] == pytest.approx(10 * np.log10(25 / 5e-6))
    assert r["max_abs_dtau_Nm"] == pytest.approx(2e-3)
    assert r["max_abs_dtau_over_rms"] == pytest.approx(2e-3 / np.sqrt(25 / 4))
    assert r["flagged_states"] == 1 and r["worst_state"] == 1
    assert r["status_counts"]["NEAR_SINGULAR"] == 1 and r["status_counts"]["SATURATED"] == 0
    assert accuracy.compare(ref, ref.copy(), st)["snr_db"] == float("inf")


def test_accuracy_without_library_says_how_to_build(tmp_path):
    r = _cli("accuracy", "--scenario", "fig7", "--states", "10", env={firmware.LIB_ENV: str(tmp_path / "x.so")})
    assert r.returncode == 2 and "./tools/mpic build" in r.stderr, r.stderr


def test_accuracy_bars_all_scenarios(tmp_path):
    """The real library: fixed >= 80 dB, float >= 120 dB on 500 states per scenario."""
    out = tmp_path / "accuracy.json"
    rc = cli.main(["accuracy", "--states", "500", "--seed", "1", "--out", str(out), "--jobs", "2"])
    doc = json.loads(out.read_text()) if out.exists() else None
    assert doc is not None, "accuracy wrote no JSON (library missing? run ./tools/mpic build)"
    assert [s["scenario"] for s in doc["scenarios"]] == ALL
    for s in doc["scenarios"]:
        assert s["states"] == 500
        for build, bar in (("fixed", 80.0), ("float", 120.0)):
            snr = s["builds"][build]["snr_db"]
            snr = float(snr) if isinstance(snr, str) else snr
            assert snr >= bar, f"{s['scenario']} {build}: {snr:.1f} dB < {bar:g} dB"
    assert rc == 0 and doc["passed"] is True


# ---------------------------------------------------------------------------------- closed loop
def _run_stub(name, n=5, dt=1e-3):
    sc = scenarios.get(name)
    t = np.arange(n) * dt
    xe = np.zeros((n, 3))
    xe[:, 0] = np.linspace(0, 0.2, n)  # x moves 0.2 m
    xe[:, 2] = np.linspace(0, 0.5, n)  # phi 0.5 rad; y still (floor applies)
    xv = np.zeros((n, 1, 3))
    xv[:, 0, 1] = np.linspace(0, 0.05, n)
    z = np.zeros((n, sc.arm.n))
    return sim.Run(scenario=sc, rate_hz=1000.0, substeps=2, t=t, q=z, qd=z, tau=z, xe_world=xe, xv_world=xv)


def test_trajectory_agreement_definition():
    from dataclasses import replace

    ref = _run_stub("fig7")
    rows, c = metrics.trajectory_agreement(ref, ref)
    assert c.passed and c.value == 0.0 and len(rows) == 6
    xe = ref.xe_world.copy()
    xe[2, 0] += 0.9e-3 * 0.2  # 0.09 % of x's peak
    xe[3, 1] += 0.9e-3 * 1e-3  # y holds still: 0.09 % of the 1-mm floor
    rows, c = metrics.trajectory_agreement(replace(ref, xe_world=xe), ref)
    assert c.passed and c.value == pytest.approx(0.9e-3)
    y = next(r for r in rows if (r["point"], r["axis"]) == ("xe", "y"))
    assert y["excursion"] == 0.0 and y["peak"] == metrics.AGREEMENT_PEAK_FLOOR_M
    xv = ref.xv_world.copy()
    xv[4, 0, 1] += 1.1e-3 * 0.05
    _, c = metrics.trajectory_agreement(replace(ref, xv_world=xv), ref)
    assert not c.passed and "xv1_y" in c.text
    short = replace(ref, t=ref.t[:3], xe_world=ref.xe_world[:3], xv_world=ref.xv_world[:3], diverged=True)
    _, c = metrics.trajectory_agreement(short, ref)
    assert not c.passed


def test_sim_firmware_without_library_is_refused(tmp_path):
    r = _cli("sim", "--scenario", "fig7", "--engine", "firmware", "--out", str(tmp_path / "x"),
             env={firmware.LIB_ENV: str(tmp_path / "missing.so")})
    assert r.returncode == 2 and "./tools/mpic build" in r.stderr and not (tmp_path / "x").exists()


@pytest.mark.parametrize("name", ["fig7", "fig8", "fig12"])
def test_sim_firmware_closed_loop(tmp_path, name):
    """The real library in the loop, the 2-s window: the scenario's criteria and the 0.1 %
    agreement with the reference run."""
    out = tmp_path / name
    rc = cli.main(["sim", "--scenario", name, "--engine", "firmware", "--out", str(out),
                   "--no-plots", "--jobs", "2"])
    s = json.loads((out / "summary.json").read_text()) if (out / "summary.json").exists() else None
    assert s is not None, "no run written (library missing? run ./tools/mpic build)"
    assert s["engine"] == "firmware" and s["scalar"] == "fixed" and s["duration_s"] == pytest.approx(2.0)
    names = [c["name"] for c in s["criteria"]]
    assert "agreement with the reference run" in names and "bounded" in names
    if name == "fig12":
        assert "joint-3 y deviation vs fig11" in names
    if name == "fig8":  # the first approach's realised impedance, with margin
        c = next(c for c in s["criteria"] if c["name"] == "(34) realised impedance residual vs force")
        assert c["value"] < 0.2 * metrics.REALISED_IMPEDANCE_RATIO_LIMIT
    failed = [f"{c['name']}: {c['text']}" for c in s["criteria"] if not c["passed"]]
    assert not failed and rc == 0


def test_fig8_criterion_fails_for_a_firmware_controller_of_another_law():
    """fig8's scenario with the firmware configured for the conventional law: its run does not
    obey the first approach's realised impedance."""
    sc = scenarios.get("fig8")
    cfg = ControllerConfig(law="conventional", end_effector=sc.end_effector,
                           virtual_points=sc.virtual_points, d_Nms=sc.d_Nms)
    with firmware.FirmwareController(sc, 1000.0, "fixed", cfg=cfg) as fw:
        run = sim.simulate(sc, duration_s=2.0, control=fw.control_fn())
    c = metrics.realised_impedance_criterion(run)
    assert not c.passed and c.value > 30 * metrics.REALISED_IMPEDANCE_RATIO_LIMIT, c.text
