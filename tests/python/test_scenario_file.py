"""Scenario files (tools/mpic_ref/scenario_file.py, docs/scenario_file.md): the paper's seven
as files, the documented example of a user's own arm through the reference, firmware and HIL
engines from the command line, and `check`."""
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mpic_ref import cli, hil, scenario_file, scenarios

REPO = Path(__file__).resolve().parents[2]
FILES = REPO / "scenarios"
EXAMPLE = FILES / "examples" / "four_link_arm.json"


def _same_target(a, b) -> bool:
    same_traj = (a.trajectory is None and b.trajectory is None) or (
        type(a.trajectory) is type(b.trajectory) and scenario_file._point_dict(a) == scenario_file._point_dict(b))
    return (a.point == b.point and same_traj and
            all(np.array_equal(getattr(a.impedance, k), getattr(b.impedance, k)) for k in "MBK"))


def test_the_paper_files_are_generated_and_load_back_to_the_builtins(tmp_path):
    subprocess.run([sys.executable, str(REPO / "tools" / "gen_scenario_files.py"), str(tmp_path)], check=True)
    for name, sc in scenarios.SCENARIOS.items():
        assert (tmp_path / f"{name}.json").read_bytes() == (FILES / f"{name}.json").read_bytes(), name
        loaded = scenario_file.load(FILES / f"{name}.json")
        for f in ("name", "title", "law", "arm", "q0", "F_e", "F_v", "d_Nms", "center_m", "duration_s",
                  "rate_hz", "tau_max_Nm", "slew_max_Nm_per_s", "timeout_periods", "saturation_steps"):
            assert getattr(loaded, f) == getattr(sc, f), (name, f)
        assert loaded.W is None and sc.W is None
        assert _same_target(loaded.end_effector, sc.end_effector), name
        assert len(loaded.virtual_points) == len(sc.virtual_points)
        assert all(_same_target(a, b) for a, b in zip(loaded.virtual_points, sc.virtual_points)), name


def test_a_paper_file_runs_as_its_scenario(tmp_path):
    out = {}
    for key, arg in (("name", ["--scenario", "fig12"]), ("file", ["--config", str(FILES / "fig12.json")])):
        assert cli.main(["sim", *arg, "--engine", "reference", "--out", str(tmp_path / key),
                         "--no-plots", "--duration", "0.3", "--jobs", "1"]) in (0, 1)
        out[key] = tmp_path / key
    assert (out["name"] / "trajectory.csv").read_bytes() == (out["file"] / "trajectory.csv").read_bytes()
    crit = lambda k: [c["name"] for c in json.loads((out[k] / "summary.json").read_text())["criteria"]]
    # fig12's own criteria; from a file without the comparison with its baseline (fig11's run)
    assert crit("file") == [c for c in crit("name") if " vs " not in c]


@pytest.mark.parametrize("engine", ["reference", "firmware", "hil"])
def test_the_example_arm_runs_on_every_engine(tmp_path, engine):
    extra = ["--transport", "inproc"] if engine == "hil" else []
    rc = cli.main(["sim", "--config", str(EXAMPLE), "--engine", engine, "--out", str(tmp_path),
                   "--no-plots", "--jobs", "1", *extra])
    s = json.loads((tmp_path / "summary.json").read_text())
    assert rc == 0 and s["passed"], s["criteria"]
    names = [c["name"] for c in s["criteria"]]
    assert "end-effector error / peak" in names and "virtual end-point 1 error / peak" in names
    if engine != "reference":
        assert any(n.startswith("agreement with") for n in names)


def test_check_names_the_stage_where_the_fixed_step_saturates(tmp_path, capsys):
    """The example with a light last link (0.1 kg, 2e-5 kg m^2; d within its stable limit):
    the fixed build accepts it but saturates at every probe state, first in task_mobility (M^-1
    J^T of a light link outside its format), and check says so (exit 0: every build accepts it)."""
    d = json.loads(EXAMPLE.read_text())
    d["arm"]["links"][3].update(mass_kg=0.1, inertia_kgm2=2e-5)
    d["d_Nms"] = 0.01
    light = tmp_path / "light.json"
    light.write_text(json.dumps(d))
    assert cli.main(["check", str(light)]) == 0
    text = capsys.readouterr().out
    assert "fixed: accepted" in text
    m = re.search(r"fixed: SNR .* (\d+) state\(s\) SATURATED \(first in task_mobility (\d+)\)", text)
    assert m and int(m.group(1)) == int(m.group(2)) > 0, text


def test_check_accepts_the_example_and_writes_its_configuration(tmp_path, capsys):
    out = tmp_path / "config.lcmbin"
    assert cli.main(["check", str(EXAMPLE), "--write-config", str(out)]) == 0
    text = capsys.readouterr().out
    for scalar in ("fixed", "float", "double"):
        assert f"{scalar}: accepted" in text
    assert "SNR" in text and "SATURATED" in text
    # The step's cost of this shape (4 joints, 1 virtual end-point) and law, as measured.
    count = cli.measured_step_count(4, 1, "second")
    assert count and f"step cost: {count:,} Cortex-M4 instructions per step" in text
    peer = cli.measured_step_count(4, 1, "second", cli.FLOAT_PEER_PRESET)
    assert peer and f"float peer: {peer:,} instructions per step" in text
    t = hil.lcmtypes()
    msg = t.controller_config_t.decode(out.read_bytes())
    sc = scenario_file.load(EXAMPLE)
    assert msg.num_joints == 4 and msg.num_virtual == 1 and msg.rate_hz == 1000.0
    assert list(msg.mass_kg[:4]) == [l.mass_kg for l in sc.arm.links]
    assert list(msg.tau_max_Nm[:4]) == [200.0, 150.0, 80.0, 40.0]
    assert (msg.timeout_periods, msg.saturation_steps) == (3, 3)


def test_check_rejects_a_file_outside_the_envelope_naming_the_parameter(tmp_path, capsys):
    d = json.loads(EXAMPLE.read_text())
    d["arm"]["links"][2]["mass_kg"] = 25.0
    bad = tmp_path / "heavy.json"
    bad.write_text(json.dumps(d))
    assert cli.main(["check", str(bad)]) == 1
    text = capsys.readouterr().out
    assert "fixed: REJECTED: outside_envelope (code 13): link 3: link mass [kg] = 25 is above the envelope's 20" in text
    assert "double: REJECTED" in text


@pytest.mark.parametrize("mutate,field", [
    (lambda d: d.pop("law"), "file: missing law"),
    (lambda d: d["arm"]["links"][0].update(mass_kg="heavy"), "arm.links[0].mass_kg: must be a finite number"),
    (lambda d: d["end_effector"].update(M=[1.0]), "end_effector.M: must hold 2 values"),
    (lambda d: d["end_effector"].update(link=9), "end_effector.link: must be an integer in 1..4"),
    (lambda d: d.update(colour="red"), "file: unknown field(s) colour"),
    (lambda d: d["virtual_points"][0].update(s_m=0.5), "virtual_points[0].s_m: 0.5 m is beyond link 2"),
])
def test_a_bad_file_names_the_field(tmp_path, capsys, mutate, field):
    d = json.loads(EXAMPLE.read_text())
    mutate(d)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(d))
    with pytest.raises(scenario_file.ScenarioFileError, match=field.replace("[", r"\[").replace("]", r"\]").replace("(", r"\(").replace(")", r"\)")):
        scenario_file.load(bad)
    assert cli.main(["check", str(bad)]) == 2
    assert cli.main(["sim", "--config", str(bad), "--out", str(tmp_path / "x")]) == 2
    assert field.split(":")[0] in capsys.readouterr().err


def test_one_of_scenario_and_config(tmp_path):
    assert cli.main(["sim", "--out", str(tmp_path)]) == 2
    assert cli.main(["sim", "--scenario", "fig7", "--config", str(EXAMPLE), "--out", str(tmp_path)]) == 2
    assert cli.main(["sim", "--config", "my_arm.toml", "--out", str(tmp_path)]) == 2
