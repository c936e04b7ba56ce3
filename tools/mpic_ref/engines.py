"""The engines a scenario runs on, and run_scenario(), behind `sim`, `demo` and `bench`.

  reference  the float64 controller (controller.py) in the loop of the reference plant (sim.py);
  firmware   the C++ controller (libmpic_ctl through firmware.py) in the same loop;
  hil        host-in-the-loop: the plant process and the firmware process over LCM (hil.py);
  pil        processor in the loop: the plant process and the firmware's Cortex-M image under
             QEMU, over its UART and the serial bridge (hil.py, target=preset; docs/link.md).

A run is judged by the scenario's criteria on the criteria window (metrics.criteria; the
baseline scenario of fig9 / fig12 runs on the same engine), its boundedness over the whole run,
and, for the firmware and HIL engines, its agreement with the run of the engine it is checked
against (firmware: the reference run; hil: the firmware-engine run) over the window. What
differs between the engines -- that comparison, the summary.json entries, the lines `sim`
prints, how runs are spread over processes -- is the data of ENGINES.
"""
from __future__ import annotations

import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from . import commands, firmware, hil, metrics, runio, scenarios, sim
from .controller import Controller

SCALARS = ("fixed", "float", "double")  # builds of the firmware controller (mpic_ctl.h)
DEFAULT_SCALAR = "fixed"


@dataclass(frozen=True)
class Settings:
    """How the runs are made: rate, simulated time, sub-steps, and the engines' options."""
    rate_hz: float = sim.DEFAULT_RATE_HZ
    duration_s: float = scenarios.DEFAULT_DURATION_S
    substeps: int = sim.DEFAULT_SUBSTEPS
    scalar: str = DEFAULT_SCALAR  # firmware, hil: the firmware build
    mode: str = "lockstep"  # hil: lockstep, realtime or triggered (hil.MODES)
    transport: str = "auto"  # hil: auto, netns or inproc
    timeout_periods: int = hil.TIMEOUT_PERIODS  # hil: the firmware's state timeout
    saturation_steps: int = hil.SATURATION_STEPS  # hil: saturated steps in a row -> safe mode
    preset: str = hil.PIL_PRESETS[0]  # pil: the cross preset whose image runs
    jobs: int = 1  # worker processes

    @property
    def window_s(self) -> float:
        """The criteria window: the paper's first 2 s, or the whole run if shorter."""
        return min(self.duration_s, scenarios.CRITERIA_WINDOW_S)


@dataclass
class Result:
    """One scenario's run on an engine, and how it is judged."""
    name: str
    engine: str
    settings: Settings
    run: sim.Run  # the whole run
    wall_s: float
    statuses: list | None = None  # firmware: the status bits of every step
    info: dict | None = None  # hil: hil.run_hil's info (transport, plant summary, telemetry)
    window: sim.Run | None = None  # the run's criteria window (judged runs)
    errs: list[dict] = field(default_factory=list)  # metrics.axis_errors of the window
    criteria: list[metrics.Criterion] = field(default_factory=list)
    agreement: list[dict] | None = None  # metrics.trajectory_agreement's rows
    extra: dict = field(default_factory=dict)  # the engine's entries of summary.json

    @property
    def scenario(self) -> scenarios.Scenario:
        return self.run.scenario

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.criteria)


# ---------------------------------------------------------------------------------- engine data
@dataclass(frozen=True)
class Engine:
    name: str
    label: Callable[[Result], str]  # after the scenario's title in `sim`'s first line
    extra: Callable[[Result], dict]  # summary.json entries (after the window and wall time)
    lines: Callable[[Result], list[str]]  # what `sim` prints after the criteria
    steps_per_s: Callable[[Result], float]  # the demo table's throughput column
    errors: tuple[type[BaseException], ...]  # failures reported to the user (exit 2)
    compare_with: str | None = None  # the engine whose run of the window this one must match
    compare_what: str = ""  # how the agreement criterion names that run
    in_pool: bool = True  # runs may go to worker processes (False: one after the other here)
    files: str = "trajectory.csv, target.csv, summary.json"  # what `sim` writes, besides plots
    normalised_out: bool = False  # `sim` prints the output directory as a Path (else as given)
    preflight: Callable[[], object] | None = None  # raises one of errors before any run
    judge_agreement: Callable[[Result], bool] = lambda r: True  # keep the agreement criterion?


def _closed_loop_rate(r: Result) -> float:
    return r.run.t.size / r.wall_s


def _firmware_extra(r: Result) -> dict:
    out = {"scalar": r.settings.scalar, "firmware_status_counts": firmware.status_counts(r.statuses)}
    if r.agreement is not None:
        out["reference_agreement"] = r.agreement
    return out


def _firmware_lines(r: Result) -> list[str]:
    counts = firmware.status_counts(r.statuses)
    flagged = ", ".join(f"{k} {v}" for k, v in counts.items() if v)
    return [f"firmware status over {len(r.statuses)} steps: {flagged or 'no bit set'}"]


HIL_TELEMETRY_KEYS = (
    "utime", "mode", "faults", "steps", "overruns", "rejected_decode", "rejected_size",
    "rejected_not_finite", "rejected_range", "rejected_seq", "rejected_implausible", "timeouts",
    "saturation_trips",
    "saturated_steps",
    "torque_limit_steps", "slew_limit_steps", "near_singular_steps", "configs_accepted",
    "configs_rejected", "compute_mean_ns", "compute_max_ns", "channels")


def _hil_telemetry(r: Result) -> dict:
    """The firmware's last logged telemetry, the counters summary.json keeps."""
    tel = r.info.get("telemetry") or {}
    return {k: tel[k] for k in HIL_TELEMETRY_KEYS if k in tel}


def _hil_extra(r: Result) -> dict:
    info = r.info
    out = {"transport": info["transport"], "lcm_url": info["lcm_url"], "hil_mode": info["mode"],
           "scalar": info["scalar"], "plant": info["plant"], "firmware_telemetry": _hil_telemetry(r),
           "command_status_or": info["status_or"], "command_faults_or": info["faults_or"],
           "lcm_log": info["files"]["log"], "target": info.get("target", "host")}
    if info.get("bridge") is not None:
        out["serial_bridge"] = info["bridge"]
    if info.get("target_timing") is not None:
        out["target_timing"] = info["target_timing"]
    if r.agreement is not None:
        out["firmware_engine_agreement"] = r.agreement
    return out


def _hil_label(r: Result) -> str:
    i = r.info
    if i.get("target", "host") != "host":
        return f" (PIL, {i['target']} image under QEMU, {i['mode']}, its UART bridged to {i['lcm_url']})"
    return f" (HIL, {i['mode']}, {i['transport']} on {i['lcm_url']}, {i['scalar']})"


def _hil_lines(r: Result) -> list[str]:
    p = r.info["plant"]
    lat = p.get("latency_ns", {})
    tel = _hil_telemetry(r)
    rejected = sum(int(tel.get(k, 0)) for k in ("rejected_decode", "rejected_size", "rejected_not_finite",
                                                 "rejected_range", "rejected_seq", "rejected_implausible"))
    plant = (f"plant: {p.get('steps', 0)} states, {p.get('steps_per_s', 0):.0f} steps/s, command "
             f"round trip p50 {lat.get('p50', -1) / 1e3:.1f} us, p99 {lat.get('p99', -1) / 1e3:.1f} us, "
             f"max {lat.get('max', -1) / 1e3:.1f} us")
    if "steps" not in tel:
        b = r.info.get("bridge") or {}
        return [plant, f"firmware: no telemetry in the log (the first comes after 0.1 s of loop time); "
                       f"serial bridge: {b.get('packets_to_lcm', '?')} packets from the board, "
                       f"{b.get('frames_to_serial', '?')} frames to it, "
                       f"{int(b.get('bad_crc', 0)) + int(b.get('bad_cobs', 0))} bad frames"]
    lines = [plant,
             f"firmware (its last logged telemetry, t = {int(tel.get('utime', 0)) / 1e6:g} s): "
             f"{tel.get('steps', '?')} steps, {rejected} states rejected, "
             f"{tel.get('timeouts', '?')} timeouts, faults 0x{int(tel.get('faults', 0)):x}"]
    if r.info["mode"] != "lockstep":
        b = r.info.get("bridge")
        link = f", {b.get('superseded', 0)} states superseded on the serial link" if b else ""
        lines.append(f"real time: {p.get('periods_without_fresh_command', '?')} of {p.get('steps', '?')} "
                     f"plant periods without a fresh command, {tel.get('overruns', '?')} firmware "
                     f"overruns{link}")
    return lines


ENGINES: dict[str, Engine] = {e.name: e for e in (
    Engine("reference", label=lambda r: "", extra=lambda r: {}, lines=lambda r: [],
           steps_per_s=_closed_loop_rate, errors=()),
    Engine("firmware", label=lambda r: f" (firmware, {r.settings.scalar})", extra=_firmware_extra,
           lines=_firmware_lines, steps_per_s=_closed_loop_rate,
           errors=(ValueError, firmware.FirmwareLibraryError), compare_with="reference",
           compare_what="the reference run", preflight=firmware.load_library),
    Engine("hil", label=_hil_label, extra=_hil_extra, lines=_hil_lines,
           steps_per_s=lambda r: r.info["plant"].get("steps_per_s", float("nan")),
           errors=(hil.HilError, ValueError, firmware.FirmwareLibraryError),
           compare_with="firmware", compare_what="the firmware-engine run", in_pool=False,
           files="trajectory.csv, target.csv, summary.json, run.lcmlog", normalised_out=True,
           # A real-time run is judged on the criteria, not on agreement: missed periods change it.
           judge_agreement=lambda r: r.settings.mode == "lockstep"),
    Engine("pil", label=_hil_label, extra=_hil_extra, lines=_hil_lines,
           steps_per_s=lambda r: r.info["plant"].get("steps_per_s", float("nan")),
           errors=(hil.HilError, ValueError, firmware.FirmwareLibraryError),
           compare_with="firmware", compare_what="the firmware-engine run", in_pool=False,
           files="trajectory.csv, target.csv, summary.json, run.lcmlog", normalised_out=True,
           judge_agreement=lambda r: r.settings.mode == "lockstep"),
)}
assert set(ENGINES) == set(commands.ENGINES)


# ---------------------------------------------------------------------------------- runs
def _closed_loop(task):
    """One closed-loop run in this process (reference or firmware controller): (name, run,
    wall seconds, firmware status per step or None)."""
    name, engine, rate_hz, duration_s, substeps, scalar = task
    t0 = time.perf_counter()
    sc = scenarios.get(name)
    statuses = control = None
    if engine == "firmware":
        statuses = []
        control = firmware.FirmwareController(sc, rate_hz, scalar).control_fn(statuses)
    run = sim.simulate(sc, rate_hz=rate_hz, duration_s=duration_s, substeps=substeps, control=control)
    return name, run, time.perf_counter() - t0, statuses


def pool_map(fn, tasks, jobs):
    """[fn(t) for t in tasks], in up to jobs worker processes (here if jobs or tasks are 1)."""
    if jobs <= 1 or len(tasks) == 1:
        return [fn(t) for t in tasks]
    with ProcessPoolExecutor(max_workers=min(jobs, len(tasks))) as ex:
        return list(ex.map(fn, tasks))


def pool_imap(fn, tasks, jobs):
    """fn(t) for t in tasks as each finishes (in any order), in up to jobs worker processes."""
    if jobs <= 1 or len(tasks) <= 1:
        for t in tasks:
            yield fn(t)
        return
    with ProcessPoolExecutor(max_workers=min(jobs, len(tasks))) as ex:
        for f in as_completed([ex.submit(fn, t) for t in tasks]):
            yield f.result()


def _task(name: str, engine: str, s: Settings, duration_s: float):
    return (name, engine, s.rate_hz, duration_s, s.substeps,
            s.scalar if engine == "firmware" else None)


def _run_all(engine: Engine, names: list[str], compare: list[str], s: Settings, out_dirs) -> tuple[
        dict[str, Result], dict[str, sim.Run]]:
    """Runs of names on the engine (over s.duration_s) and of compare on engine.compare_with
    (over the criteria window)."""
    cmp_tasks = [_task(n, engine.compare_with, s, s.window_s) for n in compare]
    if engine.in_pool:
        tasks = [_task(n, engine.name, s, s.duration_s) for n in names] + cmp_tasks
        done = pool_map(_closed_loop, tasks, s.jobs)
        runs = {n: Result(n, engine.name, s, run, wall, statuses=st)
                for n, run, wall, st in done[:len(names)]}
        return runs, {n: run for n, run, _, _ in done[len(names):]}
    # HIL: each run is two busy processes, so one after the other; the runs they are compared
    # with go to worker processes, started first.
    def hil_runs():
        out = {}
        for n in names:
            t0 = time.perf_counter()
            run, info = hil.run_hil(scenarios.get(n), s.rate_hz, s.duration_s, s.substeps,
                                    out_dirs[n], mode=s.mode, transport=s.transport,
                                    scalar=s.scalar, timeout_periods=s.timeout_periods,
                                    saturation_steps=s.saturation_steps,
                                    target=s.preset if engine.name == "pil" else None)
            out[n] = Result(n, engine.name, s, run, time.perf_counter() - t0, info=info)
        return out

    if not cmp_tasks:
        return hil_runs(), {}
    with ProcessPoolExecutor(max_workers=max(1, min(s.jobs, len(cmp_tasks)))) as ex:
        futs = ex.map(_closed_loop, cmp_tasks)
        runs = hil_runs()
        refs = {n: run for n, run, _, _ in futs}
    return runs, refs


def judge(res: Result, baseline: Result | None, compared: sim.Run | None) -> None:
    """Fill in res's window, axis errors and criteria: the scenario's (against the baseline's
    window), boundedness of the whole run, and the agreement with the compared run."""
    s = res.settings
    res.window = runio.window(res.run, s.window_s)
    res.errs = metrics.axis_errors(res.window)
    base = runio.window(baseline.run, s.window_s) if baseline is not None else None
    # By the scenario's own name: a paper scenario read from its file is judged as the paper's.
    res.criteria = metrics.criteria(res.run.scenario.name, res.window, res.errs, baseline=base)
    res.criteria.append(metrics.bounded(res.run))
    engine = ENGINES[res.engine]
    if compared is not None:
        res.agreement, agree = metrics.trajectory_agreement(res.run, compared, s.window_s,
                                                            what=engine.compare_what)
        if engine.judge_agreement(res):
            res.criteria.append(agree)


def run_scenarios(engine: str, names: list[str], settings: Settings,
                  out_dirs: dict[str, Path] | None = None, judged: bool = True,
                  compared: bool = True) -> dict[str, Result]:
    """Run the scenarios on the engine; judged: also their baselines (same engine) and (if
    compared) the runs they are compared with, and judge each of names. out_dirs: the HIL engine's
    directory per scenario (its LCM log and working files); a baseline that has none gets
    <first scenario's directory>/hil/baseline_<name>. Returns {name: Result} for names."""
    eng = ENGINES[engine]
    if eng.preflight is not None:
        eng.preflight()
    names = list(dict.fromkeys(names))
    bases = [b for b in dict.fromkeys(scenarios.baseline(n) for n in names) if b] if judged else []
    every = names + [b for b in bases if b not in names]
    dirs = dict(out_dirs or {})
    if not eng.in_pool:
        first = dirs[names[0]]
        for n in every:
            dirs.setdefault(n, Path(first) / "hil" / f"baseline_{n}")
    compare = names if judged and compared and eng.compare_with else []
    runs, refs = _run_all(eng, every, compare, settings, dirs)
    if judged:
        for n in names:
            b = scenarios.baseline(n)
            judge(runs[n], runs.get(b) if b else None, refs.get(n))
    for n in names:
        runs[n].extra = eng.extra(runs[n])
    return {n: runs[n] for n in names}


def run_scenario(engine: str, name: str, settings: Settings, out_dir: Path | None = None,
                 judged: bool = True) -> Result:
    """One scenario on the engine (run_scenarios); out_dir: the HIL engine's directory."""
    dirs = {name: Path(out_dir)} if out_dir is not None else None
    return run_scenarios(engine, [name], settings, dirs, judged)[name]


# ---------------------------------------------------------------------------------- probe
def probe_torques(sc: scenarios.Scenario, engine: str, scalar: str, t: float, data: np.ndarray,
                  rate_hz: float = sim.DEFAULT_RATE_HZ):
    """(TAU (rows, N), status per row or None) of the engine's controller at every state
    (columns in runio.probe_columns order); runio.ProbeInputError for a state it cannot
    evaluate."""
    n = sc.arm.n
    de = sc.end_effector.point.dim
    Q, QD, FE, FV = data[:, :n], data[:, n:2 * n], data[:, 2 * n:2 * n + de], data[:, 2 * n + de:]
    if engine == "reference":
        c = Controller(sc.arm, sc.controller_config(rate_hz), np.asarray(sc.q0))
        out = []
        for k in range(data.shape[0]):
            try:
                out.append(c.evaluate(t, Q[k], QD[k], FE[k], FV[k]))
            except (ValueError, np.linalg.LinAlgError) as exc:
                raise runio.ProbeInputError(f"data row {k + 1}: the reference controller cannot "
                                            f"evaluate it: {exc}") from None
        return np.array(out), None
    with firmware.FirmwareController(sc, rate_hz, scalar) as fw:
        TAU, status = fw.evaluate_many(t, Q, QD, FE, FV)
    bad = np.flatnonzero(status & firmware.STATUS_NO_TORQUE)
    if bad.size:
        names = firmware.status_names(int(np.bitwise_or.reduce(status[bad])))
        raise runio.ProbeInputError(f"the firmware ({scalar}) rejected {bad.size} state(s) "
                                    f"({', '.join(names)}), first at data row {bad[0] + 1}")
    return TAU, status
