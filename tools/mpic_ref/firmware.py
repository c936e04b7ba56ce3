"""The C++ firmware controller from Python, through its C ABI (host/ctl_abi/mpic_ctl.h).

ctypes mirrors of the header's structs (the same layout: tests/python/test_firmware_engine.py
compiles a C program against the header and compares every size and offset), loading of the
shared library `mpic_ctl` (built by `./tools/mpic build` into build/host/host/ctl_abi/), and
FirmwareController, which configures one controller handle from a scenarios.Scenario exactly as
the reference Controller is configured (same targets, same hold poses) and evaluates it:

    fw = FirmwareController(scenarios.get("fig7"), 1000.0, scalar="fixed")
    tau = fw.evaluate(t, q, qd, F_e, F_v)             # like controller.Controller.evaluate
    tau = fw.step(t, q, qd, F_e, F_v)                 # with the slew-rate memory (closed loop)
    TAU, status = fw.evaluate_many(t, Q, QD, FE, FV)  # one C call for many states

Nothing here computes a torque: every number comes from the library.
"""
from __future__ import annotations

import ctypes
import os
from ctypes import POINTER, c_char_p, c_double, c_int32, c_uint32, c_void_p
from pathlib import Path

import numpy as np

from . import controller as ctl
from . import ctl_config
from .scenarios import Scenario

REPO = Path(__file__).resolve().parents[2]
HEADER = REPO / "host" / "ctl_abi" / "mpic_ctl.h"
DEFAULT_LIB = REPO / "build" / "host" / "host" / "ctl_abi" / "libmpic_ctl.so"
LIB_ENV = "MPIC_CTL_LIB"

# The header's compile-time maxima and enum codes (those of the configuration record).
MAX_JOINTS = ctl_config.MAX_JOINTS
MAX_VIRTUAL = ctl_config.MAX_VIRTUAL
POSE_DIM = ctl_config.POSE_DIM
MAX_TASK = ctl_config.MAX_TASK
LAWS = ctl_config.LAWS
COORDS = ctl_config.COORDS
TRAJ_HOLD = ctl_config.TRAJ_HOLD
TRAJ_POLAR_QUINTIC = ctl_config.TRAJ_POLAR_QUINTIC

SCALARS = {"fixed": 0, "float": 1, "double": 2}

STATUS_SATURATED = 0x1
STATUS_TORQUE_LIMIT = 0x2
STATUS_SLEW_LIMIT = 0x4
STATUS_NEAR_SINGULAR = 0x8
STATUS_CONFIG_REJECTED = 0x10
STATUS_NOT_CONFIGURED = 0x20
STATUS_BAD_SAMPLE = 0x40
STATUS_BITS = {
    "SATURATED": STATUS_SATURATED, "TORQUE_LIMIT": STATUS_TORQUE_LIMIT,
    "SLEW_LIMIT": STATUS_SLEW_LIMIT, "NEAR_SINGULAR": STATUS_NEAR_SINGULAR,
    "CONFIG_REJECTED": STATUS_CONFIG_REJECTED, "NOT_CONFIGURED": STATUS_NOT_CONFIGURED,
    "BAD_SAMPLE": STATUS_BAD_SAMPLE,
}
# A command with one of these bits carries no torque (zero): the sample was not evaluated.
STATUS_NO_TORQUE = STATUS_NOT_CONFIGURED | STATUS_BAD_SAMPLE

# Error codes of mpic_ctl_configure.
ERROR_CODES = {
    "OK": 0, "E_SIZE": 1, "E_NOT_FINITE": 2, "E_NEGATIVE": 3, "E_POINT": 4, "E_TASK": 5,
    "E_NOT_SYMMETRIC": 6, "E_NOT_POSITIVE": 7, "E_RANGE": 8, "E_LAW": 9, "E_RATE": 10,
    "E_WEIGHT": 11, "E_MODEL": 12, "E_ENVELOPE": 13,
}


# ---------------------------------------------------------------------------------- structs
class MpicCtlPoint(ctypes.Structure):
    _fields_ = [
        ("link", c_int32),
        ("s_m", c_double),
        ("dim", c_int32),
        ("coords", c_int32),
        ("center_m", c_double * 2),
        ("M", (c_double * 3) * 3),
        ("B", (c_double * 3) * 3),
        ("K", (c_double * 3) * 3),
        ("trajectory", c_int32),
        ("hold_X", c_double * 3),
        ("quintic_r_m", c_double),
        ("quintic_tf_s", c_double),
        ("quintic_phi0_rad", c_double),
    ]


class MpicCtlConfig(ctypes.Structure):
    _fields_ = [
        ("num_joints", c_int32),
        ("length_m", c_double * MAX_JOINTS),
        ("com_m", c_double * MAX_JOINTS),
        ("mass_kg", c_double * MAX_JOINTS),
        ("inertia_kgm2", c_double * MAX_JOINTS),
        ("friction_Nms", c_double * MAX_JOINTS),
        ("gravity_mps2", c_double),
        ("law", c_int32),
        ("rate_hz", c_double),
        ("d_Nms", c_double),
        ("num_virtual", c_int32),
        ("end_effector", MpicCtlPoint),
        ("virtual_points", MpicCtlPoint * MAX_VIRTUAL),
        ("W_diag", c_double * MAX_TASK),
        ("tau_max_Nm", c_double * MAX_JOINTS),
        ("slew_max_Nm_per_s", c_double * MAX_JOINTS),
    ]


class MpicCtlSample(ctypes.Structure):
    _fields_ = [
        ("t_s", c_double),
        ("q_rad", c_double * MAX_JOINTS),
        ("qd_radps", c_double * MAX_JOINTS),
        ("f_e", c_double * POSE_DIM),
        ("f_v", (c_double * POSE_DIM) * MAX_VIRTUAL),
    ]


class MpicCtlCommand(ctypes.Structure):
    _fields_ = [
        ("tau_Nm", c_double * MAX_JOINTS),
        ("status", c_uint32),
        ("level_rank", c_int32 * 2),
    ]


def _struct_dtype(struct) -> np.dtype:
    """numpy dtype with exactly the ctypes struct's field offsets and size."""
    names, formats, offsets = [], [], []
    for name, ctype in struct._fields_:
        shape = []
        base = ctype
        while hasattr(base, "_length_"):
            shape.append(base._length_)
            base = base._type_
        kind = {c_double: np.float64, c_int32: np.int32, c_uint32: np.uint32}[base]
        names.append(name)
        formats.append((kind, tuple(shape)) if shape else kind)
        offsets.append(getattr(struct, name).offset)
    return np.dtype({"names": names, "formats": formats, "offsets": offsets,
                     "itemsize": ctypes.sizeof(struct)})


SAMPLE_DTYPE = _struct_dtype(MpicCtlSample)
COMMAND_DTYPE = _struct_dtype(MpicCtlCommand)


# ---------------------------------------------------------------------------------- library
class FirmwareLibraryError(RuntimeError):
    """The firmware controller library is missing or unusable."""


_LIBS: dict[str, ctypes.CDLL] = {}


def library_path() -> Path:
    """$MPIC_CTL_LIB if set, else build/host/host/ctl_abi/libmpic_ctl.so of this repository."""
    env = os.environ.get(LIB_ENV)
    return Path(env) if env else DEFAULT_LIB


def load_library(path: Path | str | None = None) -> ctypes.CDLL:
    """The loaded library (once per path), with the prototypes of the header set."""
    via_env = path is None and bool(os.environ.get(LIB_ENV))
    path = Path(path) if path is not None else library_path()
    key = str(path.resolve()) if path.exists() else str(path)
    if key in _LIBS:
        return _LIBS[key]
    if not path.is_file():
        raise FirmwareLibraryError(
            f"firmware controller library not found: {path}\n"
            + (f"  ({LIB_ENV} points there; unset it to use the build tree)\n" if via_env else "")
            + "  build it with `./tools/mpic build` (CMake target mpic_ctl, preset host)")
    try:
        lib = ctypes.CDLL(str(path))
        proto = (
            ("mpic_ctl_create", c_void_p, [c_int32, c_int32, c_int32]),
            ("mpic_ctl_destroy", None, [c_void_p]),
            ("mpic_ctl_configure", c_int32, [c_void_p, POINTER(MpicCtlConfig)]),
            ("mpic_ctl_step", c_uint32, [c_void_p, POINTER(MpicCtlSample), POINTER(MpicCtlCommand)]),
            ("mpic_ctl_evaluate", c_uint32,
             [c_void_p, POINTER(MpicCtlSample), POINTER(MpicCtlCommand)]),
            ("mpic_ctl_evaluate_many", c_uint32,
             [c_void_p, POINTER(MpicCtlSample), POINTER(MpicCtlCommand), c_int32]),
            ("mpic_ctl_reset", None, [c_void_p]),
            ("mpic_ctl_error_name", c_char_p, [c_int32]),
            ("mpic_ctl_config_detail", c_int32, [c_void_p, c_char_p, c_int32]),
            ("mpic_ctl_first_saturated_stage", c_int32,
             [c_void_p, POINTER(MpicCtlSample), POINTER(MpicCtlCommand)]),
            ("mpic_ctl_stage_name", c_char_p, [c_int32]),
        )
        for name, restype, argtypes in proto:
            fn = getattr(lib, name)
            fn.restype, fn.argtypes = restype, argtypes
    except (OSError, AttributeError) as exc:
        raise FirmwareLibraryError(f"cannot use the firmware controller library {path}: {exc}\n"
                                   "  rebuild it with `./tools/mpic build`") from exc
    _LIBS[key] = lib
    return lib


def error_name(code: int, lib: ctypes.CDLL | None = None) -> str:
    lib = lib or load_library()
    name = lib.mpic_ctl_error_name(int(code))
    return name.decode() if name else f"error {code}"


def status_names(status: int) -> list[str]:
    return [n for n, b in STATUS_BITS.items() if status & b]


# ---------------------------------------------------------------------------------- config
def _encode_point(src: ctl_config.PointConfig) -> MpicCtlPoint:
    out = MpicCtlPoint()
    out.link, out.s_m, out.dim, out.coords = src.link, src.s_m, src.dim, src.coords
    out.center_m[0], out.center_m[1] = src.center_m
    for name in ("M", "B", "K"):
        dst, A = getattr(out, name), getattr(src, name)
        for i in range(3):
            for j in range(3):
                dst[i][j] = A[i][j]
    out.trajectory = src.trajectory
    for i in range(POSE_DIM):
        out.hold_X[i] = src.hold_X[i]
    out.quintic_r_m, out.quintic_tf_s = src.quintic_r_m, src.quintic_tf_s
    out.quintic_phi0_rad = src.quintic_phi0_rad
    return out


def encode(cfg: ctl_config.Config) -> MpicCtlConfig:
    """The mpic_ctl_config of a configuration record."""
    c = MpicCtlConfig()
    c.num_joints = cfg.num_joints
    for name in ("length_m", "com_m", "mass_kg", "inertia_kgm2", "friction_Nms", "tau_max_Nm",
                 "slew_max_Nm_per_s"):
        dst = getattr(c, name)
        for k, x in enumerate(getattr(cfg, name)):
            dst[k] = x
    c.gravity_mps2, c.law, c.rate_hz, c.d_Nms = cfg.gravity_mps2, cfg.law, cfg.rate_hz, cfg.d_Nms
    c.num_virtual = cfg.num_virtual
    c.end_effector = _encode_point(cfg.end_effector)
    for j, vp in enumerate(cfg.virtual_points):
        c.virtual_points[j] = _encode_point(vp)
    for i, w in enumerate(cfg.W_diag):
        c.W_diag[i] = w
    return c


def make_config(sc: Scenario, rate_hz: float, cfg: ctl.ControllerConfig | None = None,
                tau_max_Nm=None, slew_max_Nm_per_s=None) -> MpicCtlConfig:
    """mpic_ctl_config of a scenario (cfg: its controller_config(rate_hz) unless given)."""
    return encode(ctl_config.from_scenario(sc, rate_hz, cfg, tau_max_Nm, slew_max_Nm_per_s))


# ---------------------------------------------------------------------------------- controller
class FirmwareController:
    """One firmware controller handle configured for a scenario (the reference's configuration).

    evaluate/step take and return what controller.Controller.evaluate does: q, qd (N,), F_e in
    the end-effector's task axes (dim), F_v the virtual end-points' forces concatenated in the
    scenario's order (their dims); tau (N,) [Nm]. last_status holds the status bits of the last
    call (evaluate_many: their OR), last_level_rank the ranks of the last single call.
    """

    def __init__(self, scenario: Scenario, rate_hz: float = 1000.0, scalar: str = "fixed", *,
                 cfg: ctl.ControllerConfig | None = None, tau_max_Nm=None,
                 slew_max_Nm_per_s=None, lib_path: Path | str | None = None):
        if scalar not in SCALARS:
            raise ValueError(f"scalar must be one of {', '.join(SCALARS)}, got {scalar!r}")
        self.scenario, self.rate_hz, self.scalar = scenario, float(rate_hz), scalar
        self.config = make_config(scenario, rate_hz, cfg, tau_max_Nm, slew_max_Nm_per_s)
        cfg = scenario.controller_config(rate_hz) if cfg is None else cfg
        self.n = scenario.arm.n
        self.dim_e = cfg.end_effector.point.dim
        self.dims_v = [vp.point.dim for vp in cfg.virtual_points]
        self.n_v = len(self.dims_v)
        self._lib = load_library(lib_path)
        self._h = None
        h = self._lib.mpic_ctl_create(SCALARS[scalar], self.n, self.n_v)
        if not h:
            raise ValueError(f"the firmware library has no {scalar} controller for {self.n} "
                             f"joints and {self.n_v} virtual end-points (mpic_ctl_create failed)")
        self._h = c_void_p(h)
        code = self._lib.mpic_ctl_configure(self._h, ctypes.byref(self.config))
        if code != 0:
            detail = self.config_detail()
            self.close()
            raise ValueError(f"firmware ({scalar}) rejected the configuration of "
                             f"{scenario.name}: {error_name(code, self._lib)} (code {code})"
                             + (f": {detail}" if detail else ""))
        self._sample = MpicCtlSample()
        self._command = MpicCtlCommand()
        self.last_status = 0
        self.last_level_rank = (0, 0)

    def config_detail(self) -> str:
        """Why the last configuration was outside the envelope, in words ("" otherwise)."""
        buf = ctypes.create_string_buffer(512)
        self._lib.mpic_ctl_config_detail(self._handle(), buf, len(buf))
        return buf.value.decode()

    # ------------------------------------------------------------------ lifetime
    def close(self) -> None:
        if self._h is not None:
            self._lib.mpic_ctl_destroy(self._h)
            self._h = None

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _handle(self):
        if self._h is None:
            raise ValueError("the firmware controller is closed")
        return self._h

    def reset(self) -> None:
        """Forget the slew-rate memory of step()."""
        self._lib.mpic_ctl_reset(self._handle())

    # ------------------------------------------------------------------ one sample
    def _fill(self, t, q, qd, F_e, F_v) -> MpicCtlSample:
        q, qd = np.asarray(q, float).ravel(), np.asarray(qd, float).ravel()
        F_e = np.asarray(F_e, float).ravel()
        nfv = sum(self.dims_v)
        F_v = np.zeros(nfv) if F_v is None or self.n_v == 0 else np.asarray(F_v, float).ravel()
        if q.size != self.n or qd.size != self.n:
            raise ValueError(f"q and qd must hold {self.n} values")
        if F_e.size != self.dim_e:
            raise ValueError(f"F_e must hold {self.dim_e} values, got {F_e.size}")
        if F_v.size != nfv:
            raise ValueError(f"F_v must hold {nfv} values, got {F_v.size}")
        s = self._sample
        ctypes.memset(ctypes.byref(s), 0, ctypes.sizeof(s))
        s.t_s = float(t)
        for k in range(self.n):
            s.q_rad[k], s.qd_radps[k] = q[k], qd[k]
        for i in range(self.dim_e):
            s.f_e[i] = F_e[i]
        off = 0
        for j, d in enumerate(self.dims_v):
            for i in range(d):
                s.f_v[j][i] = F_v[off + i]
            off += d
        return s

    def _call(self, fn, t, q, qd, F_e, F_v) -> np.ndarray:
        s = self._fill(t, q, qd, F_e, F_v)
        cmd = self._command
        self.last_status = int(fn(self._handle(), ctypes.byref(s), ctypes.byref(cmd)))
        self.last_level_rank = (int(cmd.level_rank[0]), int(cmd.level_rank[1]))
        return np.array(cmd.tau_Nm[: self.n], float)

    def evaluate(self, t: float, q, qd, F_e, F_v=None) -> np.ndarray:
        """tau of the sample, no memory (mpic_ctl_evaluate)."""
        return self._call(self._lib.mpic_ctl_evaluate, t, q, qd, F_e, F_v)

    def step(self, t: float, q, qd, F_e, F_v=None) -> np.ndarray:
        """tau of one control step, slew-rate memory carried on (mpic_ctl_step)."""
        return self._call(self._lib.mpic_ctl_step, t, q, qd, F_e, F_v)

    # ------------------------------------------------------------------ many samples
    def samples(self, t, Q, QD, FE, FV=None) -> np.ndarray:
        """Structured array (SAMPLE_DTYPE, the C layout) of T samples."""
        Q, QD = np.atleast_2d(np.asarray(Q, float)), np.atleast_2d(np.asarray(QD, float))
        T = Q.shape[0]
        FE = np.asarray(FE, float).reshape(T, -1)
        nfv = sum(self.dims_v)
        FV = np.zeros((T, nfv)) if FV is None or self.n_v == 0 else np.asarray(FV, float).reshape(T, -1)
        if Q.shape != (T, self.n) or QD.shape != (T, self.n):
            raise ValueError(f"Q and QD must be (T, {self.n})")
        if FE.shape[1] != self.dim_e:
            raise ValueError(f"FE must be (T, {self.dim_e})")
        if FV.shape[1] != nfv:
            raise ValueError(f"FV must be (T, {nfv})")
        S = np.zeros(T, dtype=SAMPLE_DTYPE)
        S["t_s"] = np.broadcast_to(np.asarray(t, float), (T,))
        S["q_rad"][:, : self.n] = Q
        S["qd_radps"][:, : self.n] = QD
        S["f_e"][:, : self.dim_e] = FE
        off = 0
        for j, d in enumerate(self.dims_v):
            S["f_v"][:, j, :d] = FV[:, off:off + d]
            off += d
        return S

    def evaluate_samples(self, S: np.ndarray) -> np.ndarray:
        """Commands (COMMAND_DTYPE) of a SAMPLE_DTYPE array, by mpic_ctl_evaluate_many."""
        S = np.ascontiguousarray(S, dtype=SAMPLE_DTYPE)
        C = np.zeros(S.shape[0], dtype=COMMAND_DTYPE)
        status = 0
        chunk = 1 << 20
        for a in range(0, S.shape[0], chunk):
            b = min(a + chunk, S.shape[0])
            status |= int(self._lib.mpic_ctl_evaluate_many(
                self._handle(), S[a:b].ctypes.data_as(POINTER(MpicCtlSample)),
                C[a:b].ctypes.data_as(POINTER(MpicCtlCommand)), b - a))
        self.last_status = status
        return C

    def evaluate_many(self, t, Q, QD, FE, FV=None) -> tuple[np.ndarray, np.ndarray]:
        """(TAU (T, N), status (T,) uint32) of T states; t a scalar or (T,) array."""
        C = self.evaluate_samples(self.samples(t, Q, QD, FE, FV))
        return np.array(C["tau_Nm"][:, : self.n]), np.array(C["status"])

    def first_saturated_stage(self, t: float, q, qd, F_e, F_v=None) -> str | None:
        """The stage of the control step after which a fixed-point value first saturated at
        this sample (its name: "task_mobility", "law", ...), None if none did; evaluates as
        evaluate() (last_status set). Fixed-point build only."""
        if self.scalar != "fixed":
            raise ValueError("first_saturated_stage: the fixed-point build only "
                             "(the floating-point builds have no per-value saturation flag)")
        s = self._fill(t, q, qd, F_e, F_v)
        cmd = self._command
        code = int(self._lib.mpic_ctl_first_saturated_stage(self._handle(), ctypes.byref(s), ctypes.byref(cmd)))
        self.last_status = int(cmd.status)
        return None if code == 0 else self._lib.mpic_ctl_stage_name(code).decode()

    def saturation_stages(self, t, Q, QD, FE, FV=None) -> dict[str, int]:
        """Over T states (as evaluate_many), how many first saturate in each stage
        (first_saturated_stage; the states without a saturation are not counted)."""
        Q = np.atleast_2d(np.asarray(Q, float))
        T = Q.shape[0]
        ts = np.broadcast_to(np.asarray(t, float), (T,))
        QD = np.asarray(QD, float).reshape(T, -1)
        FE = np.asarray(FE, float).reshape(T, -1)
        FV = None if FV is None else np.asarray(FV, float).reshape(T, -1)
        counts: dict[str, int] = {}
        for i in range(T):
            st = self.first_saturated_stage(ts[i], Q[i], QD[i], FE[i], None if FV is None else FV[i])
            if st is not None:
                counts[st] = counts.get(st, 0) + 1
        return dict(sorted(counts.items(), key=lambda kv: -kv[1]))

    def control_fn(self, statuses: list | None = None):
        """A sim.ControlFn calling step(); appends each step's status to statuses if given."""
        def control(t, q, qd, F_e, F_v):
            tau = self.step(t, q, qd, F_e, F_v)
            if statuses is not None:
                statuses.append(self.last_status)
            return tau

        return control


def status_counts(statuses) -> dict[str, int]:
    """Number of entries with each status bit set."""
    st = np.asarray(statuses, np.uint32).ravel()
    return {n: int(np.count_nonzero(st & b)) for n, b in STATUS_BITS.items()}
