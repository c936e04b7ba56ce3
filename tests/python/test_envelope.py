"""The envelope's random configurations (tools/mpic_ref/envelope.py) against the firmware builds
and the float64 reference, at a fixed seed: the generator stays inside the envelope and what the
firmware's validation accepts, the double build realises the reference's law on every state
where both find the same ranks (gravity, friction, two virtual end-points, weights, polar
turns, rates 100 Hz..10 kHz included), and the fixed build never gives a wrong torque without
flagging it."""
import json
import re

import numpy as np
import pytest

from mpic_ref import accuracy, cli, envelope, firmware
from mpic_ref import controller as ctl

SEED = 0
CASES = 60
STATES = 12
# Found by the sweep and fixed: an absolute pivot floor of M's Cholesky factor (1e-4 kg m^2:
# case 19's light arm) and of the first approach's SPD inverses (1e-6: case 69's stiff target
# under a small weight).
REGRESSION_CASES = (19, 69)
# Second approach where level 1 takes every joint (N = 2, or N = 3 with a 3-D end-effector):
# level 2's Gram matrix is rounding noise, which the float build kept above the rank threshold
# and inverted (float vs double over the sweep's 100 states -3.5, 6.3 and 6.4 dB; at these 12,
# -3.9 dB and the like) until the levels' ranks were capped by the joints left free.
FREE_JOINTS_CASES = (688, 42, 259)
FREE_JOINTS_FLOAT_SNR_DB = 60.0
# The first approach under a non-identity weight W: the realised impedance G H_A^-1 G
# inverted H_A = U^T W^2 A^-1 W^2 U (condition up to cond(W)^4 cond(A)); in the float build
# that gave -85.2, -77.6 and -56.4 dB against the double build (100 states) until it was
# computed as R^T (Q^T W A^-1 W Q)^-1 R from W U = Q R.
WEIGHTED_FIRST_CASES = (417, 206, 671)
WEIGHTED_FIRST_FLOAT_SNR_DB = 50.0
AGREE_REL = 1e-8  # |tau_double - tau_ref| / |tau_ref| per state


def _case(i: int, states: int = STATES) -> envelope.Case:
    return envelope.random_case(np.random.default_rng([SEED, i]), i, states)


@pytest.fixture(scope="module")
def cases():
    return [_case(i) for i in (*range(CASES), *REGRESSION_CASES)]


def test_the_draw_is_inside_the_envelope_and_reproducible(cases):
    for c in cases:
        arm = c.scenario.arm
        L = np.array([l.length_m for l in arm.links])
        m = np.array([l.mass_kg for l in arm.links])
        I = np.array([l.inertia_kgm2 for l in arm.links])
        assert envelope.JOINTS[0] <= arm.n <= envelope.JOINTS[1]
        assert np.all((L >= envelope.LENGTH_M[0]) & (L <= envelope.LENGTH_M[1]))
        assert L.max() / L.min() <= envelope.LENGTH_RATIO * (1 + 1e-12)
        assert np.all((m >= envelope.MASS_KG[0]) & (m <= envelope.MASS_KG[1]))
        assert m.max() / m.min() <= envelope.MASS_RATIO * (1 + 1e-12)
        assert np.all((I >= envelope.INERTIA_KGM2[0]) & (I <= np.minimum(envelope.INERTIA_KGM2[1], m * L * L)))
        assert 0 <= arm.gravity_mps2 <= envelope.GRAVITY_MPS2
        assert envelope.RATE_HZ[0] <= c.rate_hz <= envelope.RATE_HZ[1]
        assert len(c.cfg.virtual_points) <= min(envelope.MAX_VIRTUAL, arm.n - 1)
        assert np.all(np.abs(c.QD) <= envelope.QD_MAX_RADPS)
    again = _case(7)
    assert np.array_equal(again.Q, cases[7].Q) and again.describe() == cases[7].describe()
    kinds = {(c.cfg.law, len(c.cfg.virtual_points)) for c in cases}
    assert {(law, nv) for law in (ctl.CONVENTIONAL, ctl.FIRST, ctl.SECOND) for nv in (0, 1, 2)} <= kinds
    assert any(c.scenario.arm.gravity_mps2 > 0 for c in cases)
    assert any(any(b > 0 for b in c.scenario.arm.friction_Nms) for c in cases)
    assert any(c.cfg.W is not None for c in cases)
    assert any(c.cfg.end_effector.point.coords == "polar" for c in cases)


def test_the_double_build_realises_the_reference_law(cases):
    """Every case is accepted by the float and double builds (every shape), and the double
    build's torque agrees with the reference's to AGREE_REL wherever the two find the same
    ranks. (Where they do not, the rank thresholds differ by design: docs/controller.md.)"""
    compared = mismatched = 0
    for c in cases:
        args = (c.t, c.Q, c.QD, c.FE, c.FV)
        with firmware.FirmwareController(c.scenario, c.rate_hz, "float", cfg=c.cfg):
            pass
        with firmware.FirmwareController(c.scenario, c.rate_hz, "double", cfg=c.cfg) as fd:
            C = fd.evaluate_samples(fd.samples(*args))
        tau = C["tau_Nm"][:, : c.scenario.arm.n]
        ref = ctl.Controller(c.scenario.arm, c.cfg, np.asarray(c.scenario.q0))
        for s in range(c.t.size):
            tr, info = ref.evaluate(c.t[s], c.Q[s], c.QD[s], c.FE[s], c.FV[s], return_info=True)
            if list(C["level_rank"][s][: len(info.level_ranks)]) != list(info.level_ranks):
                mismatched += 1
                continue
            compared += 1
            err = np.linalg.norm(tau[s] - tr) / max(np.linalg.norm(tr), 1e-300)
            assert err <= AGREE_REL, (f"case {c.index} state {s}: relative torque error {err:.3g}",
                                      c.describe())
    assert compared >= 0.9 * (compared + mismatched)


@pytest.mark.parametrize("index", FREE_JOINTS_CASES)
def test_a_level_has_at_most_the_joints_the_level_above_leaves_free(index):
    """The float build against the double build at the float32-rounded states (the sweep's
    float_vs_double) on a second-approach case whose end-effector takes every joint: level 2
    gets at most the N - rank_1 joints level 1 leaves free (0 where the end-effector is not
    singular), not the rank of its Gram matrix's rounding noise."""
    c = _case(index)
    args32 = [accuracy.as_float32(a) for a in (c.t, c.Q, c.QD, c.FE, c.FV)]
    with firmware.FirmwareController(c.scenario, c.rate_hz, "double", cfg=c.cfg) as fd:
        td, _ = fd.evaluate_many(*args32)
        ranks = fd.evaluate_samples(fd.samples(*args32))["level_rank"]
    with firmware.FirmwareController(c.scenario, c.rate_hz, "float", cfg=c.cfg) as ff:
        tf, _ = ff.evaluate_many(*args32)
    assert c.cfg.law == "second" and c.scenario.arm.n <= 3
    ranks = np.asarray(ranks)
    assert (ranks[:, 1] <= c.scenario.arm.n - ranks[:, 0]).all()
    assert (ranks[:, 1] == 0).sum() >= len(ranks) // 2
    assert accuracy.snr_db(td, tf) >= FREE_JOINTS_FLOAT_SNR_DB, c.describe()


@pytest.mark.parametrize("index", WEIGHTED_FIRST_CASES)
def test_the_first_approach_under_a_weight_keeps_the_float_builds_accuracy(index):
    """The float build against the double build at the float32-rounded states on a weighted
    first-approach case (the realised impedance from the QR factorisation of W U_p)."""
    c = _case(index)
    assert c.cfg.law == "first" and c.cfg.W is not None
    args32 = [accuracy.as_float32(a) for a in (c.t, c.Q, c.QD, c.FE, c.FV)]
    with firmware.FirmwareController(c.scenario, c.rate_hz, "double", cfg=c.cfg) as fd:
        td, _ = fd.evaluate_many(*args32)
    with firmware.FirmwareController(c.scenario, c.rate_hz, "float", cfg=c.cfg) as ff:
        tf, _ = ff.evaluate_many(*args32)
    assert accuracy.snr_db(td, tf) >= WEIGHTED_FIRST_FLOAT_SNR_DB, c.describe()


def test_the_fixed_build_flags_every_wrong_torque(cases):
    """Where the fixed build accepts a configuration, a state whose torque is more than 1 % off
    the double build's carries SATURATED: a wrong torque is never silent."""
    accepted = 0
    for c in cases:
        args = (c.t, c.Q, c.QD, c.FE, c.FV)
        try:
            with firmware.FirmwareController(c.scenario, c.rate_hz, "fixed", cfg=c.cfg) as ff:
                tf, sf = ff.evaluate_many(*args)
        except ValueError as exc:
            # the fixed formats' range check, nothing else, naming the parameter
            assert re.search(r"out_of_range \(code 8\): .+ is outside its number format's range", str(exc)), str(exc)
            continue
        accepted += 1
        with firmware.FirmwareController(c.scenario, c.rate_hz, "double", cfg=c.cfg) as fd:
            td, _ = fd.evaluate_many(*args)
        err = np.linalg.norm(tf - td, axis=1) / np.maximum(np.linalg.norm(td, axis=1), 1e-300)
        silent = (err > 1e-2) & ((sf & firmware.STATUS_SATURATED) == 0)
        assert not silent.any(), (c.index, err[silent], c.describe())
    assert accepted > 0


STAGES = ("task_kinematics", "task_mobility", "end_effector_inertia", "dissipation",
          "natural_acceleration", "task_deviation", "target_accel", "law", "joint_torque",
          "apply_limits")


def test_each_saturated_state_names_the_stage_where_the_step_first_saturated(cases):
    """firmware.FirmwareController.first_saturated_stage (mpic_ctl_first_saturated_stage): over
    the accepted fixed-build cases, a state names a stage of the step exactly when its command
    carries SATURATED, with the same command as evaluate(); the floating builds refuse."""
    saturating = 0
    for c in cases:
        args = (c.t, c.Q, c.QD, c.FE, c.FV)
        try:
            ff = firmware.FirmwareController(c.scenario, c.rate_hz, "fixed", cfg=c.cfg)
        except ValueError:
            continue
        with ff:
            tau, status = ff.evaluate_many(*args)
            for i in range(len(c.t)):
                stage = ff.first_saturated_stage(c.t[i], c.Q[i], c.QD[i], c.FE[i], c.FV[i])
                assert ff.last_status == status[i]
                assert (stage is not None) == bool(status[i] & firmware.STATUS_SATURATED), (c.index, i, stage)
                assert stage is None or stage in STAGES
            counts = ff.saturation_stages(*args)
            assert sum(counts.values()) == int(np.count_nonzero(status & firmware.STATUS_SATURATED))
            saturating += bool(counts)
    assert saturating > 0
    c = cases[0]
    with firmware.FirmwareController(c.scenario, c.rate_hz, "double", cfg=c.cfg) as fd:
        with pytest.raises(ValueError, match="fixed-point build only"):
            fd.first_saturated_stage(c.t[0], c.Q[0], c.QD[0], c.FE[0], c.FV[0])
    lib = firmware.load_library()
    assert [lib.mpic_ctl_stage_name(k).decode() for k in range(len(STAGES) + 1)] == ["none", *STAGES]
    assert lib.mpic_ctl_stage_name(len(STAGES) + 1) == b"unknown"


def test_the_sweep_command_reports_and_writes_json(tmp_path, capsys):
    out = tmp_path / "sweep.json"
    code = cli.main(["accuracy", "--arms", "4", "--states", "5", "--seed", "3", "--jobs", "1",
                     "--out", str(out)])
    text = capsys.readouterr().out
    doc = json.loads(out.read_text())
    assert doc["arms"] == 4 and doc["states_per_arm"] == 5 and len(doc["cases"]) == 4
    assert "double build vs reference" in text and "worst configurations" in text
    sm = doc["summary"]
    ok = all(sm[f"{b}_below_bar"] == 0 and sm["rejected"][b] == 0 for b in envelope.BARS_DB) \
        and sm["fixed_saturated_configs"] == 0
    assert code == (0 if ok else 1)
    assert doc["summary"]["double_vs_ref"]["n"] == 4
    # Saturating configurations by their most frequent first-saturating stage.
    by_stage = sm["fixed_saturated_by_stage"]
    assert sum(by_stage.values()) == sm["fixed_saturated_configs"]
    assert all(name in STAGES for name in by_stage)
    for r in doc["cases"]:
        assert sum(r["fixed_saturation_stages"].values()) == r["saturated_states"].get("fixed", 0)
    assert cli.main(["accuracy", "--arms", "2", "--scenario", "fig7"]) == 2


def test_the_limits_are_the_firmwares():
    """envelope.py draws from the limits configure() checks (firmware's envelope.hpp)."""
    import re
    from pathlib import Path
    text = (Path(__file__).resolve().parents[2] / "firmware/include/mpic/control/envelope.hpp").read_text()
    cxx = {m[0]: float(m[1]) for m in re.findall(r"inline constexpr double (k\w+) = ([0-9.e+-]+);", text)}
    pairs = {
        ("kLengthMinM", "kLengthMaxM"): envelope.LENGTH_M, ("kMassMinKg", "kMassMaxKg"): envelope.MASS_KG,
        ("kInertiaMinKgm2", "kInertiaMaxKgm2"): envelope.INERTIA_KGM2,
        ("kTargetMassMinKg", "kTargetMassMaxKg"): envelope.TARGET_M_KG,
        ("kTargetInertiaMinKgm2", "kTargetInertiaMaxKgm2"): envelope.TARGET_M_KGM2,
        ("kWeightMin", "kWeightMax"): envelope.WEIGHT, ("kRateMinHz", "kRateMaxHz"): envelope.RATE_HZ,
    }
    for (lo, hi), want in pairs.items():
        assert (cxx[lo], cxx[hi]) == want, (lo, hi)
    assert cxx["kMassRatioMax"] == envelope.MASS_RATIO
    assert cxx["kGravityMaxMps2"] == envelope.GRAVITY_MPS2
    assert cxx["kFrictionMaxNms"] == envelope.FRICTION_NMS
    assert cxx["kTargetViscosityMax"] == envelope.TARGET_B[1]
    assert cxx["kTargetStiffnessMax"] == envelope.TARGET_K[1]
    assert cxx["kDissipationMaxNms"] == envelope.D_NMS[1]
    assert cxx["kDissipationStepMax"] == envelope.DISSIPATION_STEP_MAX
    assert cxx["kInertiaBoundFrac"] == envelope.INERTIA_BOUND_FRAC
    assert envelope.LENGTH_M[1] / envelope.LENGTH_M[0] == envelope.LENGTH_RATIO


def test_a_configuration_outside_the_envelope_is_rejected_naming_the_parameter():
    import dataclasses
    from mpic_ref import scenarios
    from mpic_ref.arm import Arm, TABLE_I_LINK
    sc = scenarios.get("fig7")
    heavy = dataclasses.replace(TABLE_I_LINK, mass_kg=25.0)
    arm = Arm(links=(TABLE_I_LINK, TABLE_I_LINK, heavy) + (TABLE_I_LINK,) * 3)
    bad = dataclasses.replace(sc, arm=arm)
    for scalar in ("fixed", "float", "double"):
        with pytest.raises(ValueError) as exc:
            firmware.FirmwareController(bad, 1000.0, scalar)
        assert "outside_envelope (code 13): link 3: link mass [kg] = 25 is above the envelope's 20" in str(exc.value)
    with pytest.raises(ValueError, match=r"control rate \[Hz\] = 20000 is above the envelope's 10000"):
        firmware.FirmwareController(sc, 20000.0, "double")


def test_a_dissipation_beyond_its_stable_limit_for_the_arm_and_rate_is_rejected():
    """d of (51)/(52) at most min_k I_k / (2 dt) (envelope.dissipation_max_Nms, the firmware's
    check): fig7's arm with one light link at 1 kHz takes d at that limit and rejects d above it
    in every build, naming the limit; the draw keeps every case's d within it."""
    import dataclasses
    from mpic_ref import scenarios
    from mpic_ref.arm import Arm, TABLE_I_LINK
    sc = scenarios.get("fig7")
    light = dataclasses.replace(TABLE_I_LINK, inertia_kgm2=1e-4)
    arm = Arm(links=(TABLE_I_LINK,) * 4 + (light, TABLE_I_LINK))
    d_max = envelope.dissipation_max_Nms(arm, 1000.0)
    assert d_max == pytest.approx(0.05, rel=1e-12)
    for scalar in ("float", "double"):
        with firmware.FirmwareController(dataclasses.replace(sc, arm=arm, d_Nms=d_max), 1000.0, scalar):
            pass
        with pytest.raises(ValueError) as exc:
            firmware.FirmwareController(dataclasses.replace(sc, arm=arm, d_Nms=1.0), 1000.0, scalar)
        assert ("outside_envelope (code 13): dissipation gain d [N m s/rad] (at most min_k I_k / (2 dt) "
                "for this arm and rate) = 1 is above the envelope's 0.05") in str(exc.value)
    for case in envelope.cases(60, states=1):
        assert case.cfg.d_Nms <= envelope.dissipation_max_Nms(case.scenario.arm, case.rate_hz)


def test_a_range_rejection_names_the_compiled_parameter_and_the_sweep_counts_them():
    """Inside the envelope, beyond the fixed formats: the fixed build's rejection names the
    compiled parameter, where it is, its value and the format's range; the floating builds take
    the configuration; the sweep's summary counts the rejections by that parameter."""
    import dataclasses
    from mpic_ref import scenarios
    sc = scenarios.get("fig7")
    ee = sc.end_effector
    M, K = ee.impedance.M.copy(), ee.impedance.K.copy()
    M[1, 1], K[1, 1] = 0.01, 20000.0
    ee = dataclasses.replace(ee, impedance=dataclasses.replace(ee.impedance, M=M, K=K))
    light = dataclasses.replace(sc, end_effector=ee)
    with pytest.raises(ValueError) as exc:
        firmware.FirmwareController(light, 1000.0, "fixed")
    m = re.search(r"out_of_range \(code 8\): end-effector axis 2: target gain M_eff\^-1 K_t \[1/s\^2\] = "
                  r"(\S+) is outside its number format's range \+-32768$", str(exc.value))
    assert m, str(exc.value)
    m_eff = 0.01 + 0.5e-3 * ee.impedance.B[1, 1] + 0.25e-6 * 20000.0
    assert float(m.group(1)) == pytest.approx(20000.0 / m_eff, rel=1e-5)
    for scalar in ("float", "double"):
        with firmware.FirmwareController(light, 1000.0, scalar):
            pass
    assert envelope.rejection_parameter(str(exc.value)) == "target gain M_eff^-1 K_t [1/s^2]"
    results = [{"rejected": {"fixed": str(exc.value)}, "snr_db": {}, "saturated_states": {}},
               {"rejected": {"fixed": "firmware (fixed) rejected the configuration of x: out_of_range (code 8): "
                                      "link 2: torque limit [N m] = 1e+06 is outside its number format's range +-8192"},
                "snr_db": {}, "saturated_states": {}},
               {"rejected": {}, "snr_db": {}, "saturated_states": {}}]
    assert envelope.summarise(results)["fixed_rejected_by"] == {"target gain M_eff^-1 K_t [1/s^2]": 1,
                                                               "torque limit [N m]": 1}
