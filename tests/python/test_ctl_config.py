"""The configuration record (mpic_ref/ctl_config.py) and its two encodings: the C ABI's ctypes
struct (firmware.encode) and the LCM message controller_config_t (hil.encode_config).

Both encode the same record field by field, under the C++ Config's names; the LCM message
adds only its header (utime, seq, version) and the loop settings. Needs the lcm-gen Python
types of the host build (`./tools/mpic build`)."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mpic_ref import ctl_config, firmware, hil, scenarios
from mpic_ref.controller import ControllerConfig

ALL = list(scenarios.SCENARIOS)
LCM_ONLY = {"utime", "seq", "version", "timeout_periods", "saturation_steps", "safe_damping_Nms",
            "safe_tau_max_Nm", "plausible_accel_radps2", "plausible_angle_tol_rad"}


def _plain(x):
    """ctypes arrays and structs, LCM messages, tuples -> nested lists / dicts of numbers."""
    if dataclasses.is_dataclass(x):
        return {f.name: _plain(getattr(x, f.name)) for f in dataclasses.fields(x)}
    if hasattr(x, "_fields_"):
        return {name: _plain(getattr(x, name)) for name, _ in x._fields_}
    if hasattr(x, "__slots__") and hasattr(x, "encode"):
        return {k: _plain(getattr(x, k)) for k in x.__slots__ if k not in LCM_ONLY}
    if isinstance(x, (list, tuple)) or hasattr(x, "_length_"):
        return [_plain(v) for v in x]
    return x


def _configs():
    for name in ALL:
        sc = scenarios.get(name)
        yield name, "1 kHz", ctl_config.from_scenario(sc, 1000.0)
        yield name, "limits", ctl_config.from_scenario(sc, 500.0, tau_max_Nm=40.0,
                                                      slew_max_Nm_per_s=range(1, sc.arm.n + 1))
        n = sum(p.point.dim for p in (*sc.virtual_points, sc.end_effector))
        W = np.diag(np.arange(1.0, n + 1))
        cfg = ControllerConfig(law=sc.law, end_effector=sc.end_effector,
                               virtual_points=sc.virtual_points, d_Nms=sc.d_Nms, W=W, rate_hz=250.0)
        yield name, "W", ctl_config.from_scenario(sc, 250.0, cfg)


@pytest.mark.parametrize("name,what,cfg", list(_configs()), ids=lambda x: x if isinstance(x, str) else "")
def test_both_encodings_carry_the_record(name, what, cfg):
    rec = _plain(cfg)
    assert _plain(firmware.encode(cfg)) == rec
    t = hil.lcmtypes()
    msg = t.controller_config_t.decode(hil.encode_config(cfg, seq=3, timeout_periods=7).encode())
    assert _plain(msg) == rec
    assert (msg.seq, msg.version, msg.timeout_periods) == (3, t.controller_config_t.VERSION, 7)
    assert msg.saturation_steps == hil.SATURATION_STEPS == 3
    msg = t.controller_config_t.decode(hil.encode_config(cfg, saturation_steps=1).encode())
    assert msg.saturation_steps == 1
    n = cfg.num_joints
    assert list(msg.safe_damping_Nms) == [hil.SAFE_DAMPING_NMS] * n + [0.0] * (6 - n)
    assert list(msg.safe_tau_max_Nm) == [hil.SAFE_TAU_MAX_NM] * n + [0.0] * (6 - n)


def test_the_record_has_the_fields_of_the_struct_and_the_message():
    names = [f.name for f in dataclasses.fields(ctl_config.Config)]
    assert names == [name for name, _ in firmware.MpicCtlConfig._fields_]
    point = [f.name for f in dataclasses.fields(ctl_config.PointConfig)]
    assert point == [name for name, _ in firmware.MpicCtlPoint._fields_]
    t = hil.lcmtypes()
    assert set(t.controller_config_t.__slots__) - LCM_ONLY == set(names)
    assert set(t.point_config_t.__slots__) == set(point)


def test_the_scenario_and_the_firmware_engine_use_one_record():
    sc = scenarios.get("fig12")
    cfg = ctl_config.from_scenario(sc, 1000.0)
    assert bytes(firmware.make_config(sc, 1000.0)) == bytes(firmware.encode(cfg))
    assert hil.config_message(sc, 1000.0).encode() == hil.encode_config(cfg).encode()
    assert cfg.end_effector.trajectory == ctl_config.TRAJ_POLAR_QUINTIC
    assert cfg.virtual_points[1] == ctl_config.PointConfig()  # unused: all zero
