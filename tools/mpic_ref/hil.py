"""Host-in-the-loop over LCM: the messages of a scenario, and the launcher of `sim --engine hil`.

The two processes (host_sim/): `mpic_plant` (the double-precision plant; it also acts as the host
that sends the configuration) and `mpic_firmware_node` (the firmware's control loop with the
fixed-point controller). They talk LCM (lcmtypes/). The launcher runs them

  * in a private network namespace (`unshare -n`, loopback up, 224.0.0.0/4 routed on lo) over UDP
    multicast with ttl=0 -- nothing leaves the namespace; or, where no namespace can be made
    (not root),
  * in one process (`mpic_hil`) over memq://, and says so; with a fault spec (run_hil's
    `faults`), in one process with a seeded fault link between the plant and the node
    (docs/timing.md).

The network rule this keeps: LCM's UDP multicast (udpm://) is used only inside a private
network namespace the launcher creates itself (loopback up, the multicast route on lo, ttl=0),
so no packet leaves loopback; LCM's default URL is never used, and outside such a namespace a
run is in-process over memq:// only.

Nothing here computes a torque or integrates the plant: the numbers come from the C++ programs;
this module builds their inputs (the LCM-encoded controller_config_t, the plant's run spec) and
reads their outputs back into a sim.Run for the reference's criteria, files and plots.
"""
from __future__ import annotations

import importlib
import json
import os
import sys
from pathlib import Path

import numpy as np

from . import ctl_config
from .scenarios import Scenario

REPO = Path(__file__).resolve().parents[2]
BUILD_ENV = "MPIC_HOST_BUILD"  # another host build tree than build/host (its programs and types)
DEFAULT_BUILD = Path(os.environ.get(BUILD_ENV) or REPO / "build" / "host")

# Loop settings sent with every scenario configuration (controller_config_t, docs/hil.md).
TIMEOUT_PERIODS = 3            # no valid state for 3 control periods -> safe mode
SATURATION_STEPS = 3           # 3 saturated control steps in a row -> safe mode
SAFE_DAMPING_NMS = 2.0         # safe-mode joint damping [N m s/rad]
SAFE_TAU_MAX_NM = 10.0         # safe-mode torque bound per joint [N m]
# The sample gate's plausibility rule (docs/hil.md, "Plausibility"): |qdd| <= 1e4 rad/s^2 (9 times
# fig11's 1.1e3), angles within 1 mrad of what the velocities allow (an encoder of >= 6,283
# counts per turn). A scenario's loop settings may change them (0: off).
PLAUSIBLE_ACCEL_RADPS2 = 1e4
PLAUSIBLE_ANGLE_TOL_RAD = 1e-3


class HilError(RuntimeError):
    """A failure of the HIL tooling with a message for the user."""


def lcm_python_dir(build_dir: Path = DEFAULT_BUILD) -> Path:
    return build_dir / "lcmtypes" / "python"


def lcmtypes(build_dir: Path = DEFAULT_BUILD):
    """The lcm-gen Python package `mpic` of the build tree (generated at build time)."""
    d = lcm_python_dir(build_dir)
    if not (d / "mpic" / "__init__.py").is_file():
        raise HilError(f"the generated LCM Python types are missing in {d}; build with "
                       "`./tools/mpic build` (lcm-gen runs at build time)")
    if str(d) not in sys.path:
        sys.path.insert(0, str(d))
    return importlib.import_module("mpic")


def _point_msg(t, src: ctl_config.PointConfig):
    p = t.point_config_t()
    p.link, p.s_m, p.dim, p.coords = src.link, src.s_m, src.dim, src.coords
    p.center_m = list(src.center_m)
    p.M, p.B, p.K = ([list(row) for row in getattr(src, name)] for name in ("M", "B", "K"))
    p.trajectory = src.trajectory
    p.hold_X = list(src.hold_X)
    p.quintic_r_m = src.quintic_r_m
    p.quintic_tf_s = src.quintic_tf_s
    p.quintic_phi0_rad = src.quintic_phi0_rad
    return p


def encode_config(cfg: ctl_config.Config, seq: int = 1, build_dir: Path = DEFAULT_BUILD,
                  timeout_periods: int = TIMEOUT_PERIODS,
                  saturation_steps: int = SATURATION_STEPS,
                  plausible_accel_radps2: float = PLAUSIBLE_ACCEL_RADPS2,
                  plausible_angle_tol_rad: float = PLAUSIBLE_ANGLE_TOL_RAD):
    """controller_config_t of a configuration record, plus the loop settings (the state
    timeout, the saturation run, safe mode and the plausibility rule, which only the LCM
    message carries)."""
    t = lcmtypes(build_dir)
    m = t.controller_config_t()
    m.utime, m.seq, m.version = 0, int(seq), t.controller_config_t.VERSION
    n = cfg.num_joints
    m.num_joints = n
    for name in ("length_m", "com_m", "mass_kg", "inertia_kgm2", "friction_Nms", "tau_max_Nm",
                 "slew_max_Nm_per_s"):
        setattr(m, name, list(getattr(cfg, name)))
    m.gravity_mps2 = cfg.gravity_mps2
    m.law, m.rate_hz, m.d_Nms = cfg.law, cfg.rate_hz, cfg.d_Nms
    m.end_effector = _point_msg(t, cfg.end_effector)
    m.num_virtual = cfg.num_virtual
    m.virtual_points = [_point_msg(t, vp) for vp in cfg.virtual_points]
    m.W_diag = list(cfg.W_diag)
    m.timeout_periods = int(timeout_periods)
    m.saturation_steps = int(saturation_steps)
    m.plausible_accel_radps2 = float(plausible_accel_radps2)
    m.plausible_angle_tol_rad = float(plausible_angle_tol_rad)
    m.safe_damping_Nms = [SAFE_DAMPING_NMS if k < n else 0.0 for k in range(ctl_config.MAX_JOINTS)]
    m.safe_tau_max_Nm = [SAFE_TAU_MAX_NM if k < n else 0.0 for k in range(ctl_config.MAX_JOINTS)]
    return m


def config_message(sc: Scenario, rate_hz: float, seq: int = 1, build_dir: Path = DEFAULT_BUILD,
                   timeout_periods: int = TIMEOUT_PERIODS, saturation_steps: int = SATURATION_STEPS,
                   **limits):
    """controller_config_t of a scenario: the configuration record the firmware engine encodes
    too (ctl_config.from_scenario), plus the loop settings (the plausibility rule's from the
    scenario, else the defaults)."""
    accel = sc.plausible_accel_radps2
    tol = sc.plausible_angle_tol_rad
    return encode_config(ctl_config.from_scenario(sc, rate_hz, **limits), seq, build_dir,
                         timeout_periods, saturation_steps,
                         PLAUSIBLE_ACCEL_RADPS2 if accel is None else accel,
                         PLAUSIBLE_ANGLE_TOL_RAD if tol is None else tol)


def point_list(sc: Scenario) -> list[dict]:
    """The physical points of the scenario, end-effector first: link and distance [m]."""
    pts = [sc.end_effector.point] + [vp.point for vp in sc.virtual_points]
    return [{"link": int(p.link), "s_m": float(p.s_m)} for p in pts]


def arm_dict(sc: Scenario) -> dict:
    arm = sc.arm
    return {"length_m": [l.length_m for l in arm.links], "com_m": [l.com_m for l in arm.links],
            "mass_kg": [l.mass_kg for l in arm.links],
            "inertia_kgm2": [l.inertia_kgm2 for l in arm.links],
            "friction_Nms": [float(x) for x in np.asarray(arm.friction_Nms, float)],
            "gravity_mps2": float(arm.gravity_mps2)}


# ---------------------------------------------------------------------------------- the run
# lockstep: a command per state on sample time; realtime: the firmware's own periodic loop;
# triggered: the firmware ticks on each state's arrival, a watchdog when none comes (the plant
# runs its wall-clock schedule in both of the last two).
MODES = ("lockstep", "realtime", "triggered")
TRANSPORTS = ("auto", "netns", "inproc")
# UDP multicast group of the two-process run: inside the private namespace only, ttl=0.
NETNS_LCM_URL = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=2097152"
# Wall-clock limits of the tooling [s]: one run is seconds; these catch a hung process.
RUN_TIMEOUT_S = 600.0
NODE_IDLE_EXIT_S = 5.0   # the firmware node exits after this long without any message
NODE_STOP_TIMEOUT_S = 5.0


def _bins(build_dir: Path) -> dict[str, Path]:
    b = build_dir / "host_sim"
    return {"plant": b / "plant" / "mpic_plant", "node": b / "firmware_node" / "mpic_firmware_node",
            "hil": b / "hil" / "mpic_hil", "bridge": b / "serial_bridge" / "mpic_serial_bridge"}


# Processor in the loop (docs/link.md): the firmware is the Cortex-M image of a cross preset
# under QEMU, its UART0 on a unix socket, the serial bridge between it and LCM.
PIL_PRESETS = ("cortex-m4", "cortex-m3")
# The PIL images' memory budgets (docs/link.md, "Measured"): flash = text + data, RAM = data +
# bss (the 8-KiB stack included). RAM holds for every shape, flash for every shape with at most
# PIL_FLASH_BUDGET_MAX_VIRTUAL virtual end-points (N = 5 and 6 with two are above it).
PIL_FLASH_BUDGET_BYTES = 128 * 1024
PIL_RAM_BUDGET_BYTES = 32 * 1024
PIL_FLASH_BUDGET_MAX_VIRTUAL = 1
QEMU = "qemu-system-arm"
QEMU_ICOUNT_SHIFT = 0  # 1 ns of virtual time per instruction (docs/target.md)
PIL_SOCKET_WAIT_S = 10.0  # QEMU's socket appears within this [s]


def pil_image(preset: str, n: int, nv: int, build_dir: Path = DEFAULT_BUILD,
              standalone: bool = False) -> tuple[Path, dict]:
    """(ELF, manifest) of the PIL image of shape (n, nv) for the cross preset (built beside the
    host build: build/<preset>/mpic_pil.json); standalone: the board image (no semihosting, real
    time from reset: firmware/app/CMakeLists.txt, MPIC_BOARD_SHAPES)."""
    if preset not in PIL_PRESETS:
        raise HilError(f"the PIL target must be one of {', '.join(PIL_PRESETS)}, got {preset!r}")
    manifest = Path(build_dir).parent / preset / "mpic_pil.json"
    if not manifest.is_file():
        raise HilError(f"{manifest} is missing: build the {preset} preset (`./tools/mpic build`)")
    m = json.loads(manifest.read_text())
    key = "board_images" if standalone else "images"
    for img in m.get(key, []):
        if img["joints"] == n and img["virtual"] == nv:
            elf = Path(img["elf"])
            if not elf.is_file():
                raise HilError(f"{elf} is missing: build the {preset} preset (`./tools/mpic build`)")
            return elf, m
    shapes = ", ".join(f"({i['joints']}, {i['virtual']})" for i in m.get(key, []))
    what = "standalone board image" if standalone else "PIL image"
    where = "MPIC_BOARD_SHAPES" if standalone else "the emulator's images"
    raise HilError(f"no {what} of {n} joints and {nv} virtual end-points for {preset} "
                   f"(the images: {shapes}; firmware/app/CMakeLists.txt, {where})")


def qemu_pil_command(elf: Path, manifest: dict, socket: Path, semihost_log: Path,
                     realtime: bool = False) -> list[str]:
    """QEMU running a PIL image, its UART0 a unix socket server that waits for the bridge, its
    semihosting console (the timing lines) into semihost_log; realtime: the image's real-time
    mode (its semihosting command line says `realtime`)."""
    args = ",arg=mpic_pil,arg=realtime" if realtime else ""
    return [QEMU, "-M", manifest["qemu_machine"], "-cpu", manifest["qemu_cpu"], "-display", "none",
            "-monitor", "none", "-nic", "none", "-serial", f"unix:{socket},server=on,wait=on",
            "-chardev", f"file,id=semihost,path={semihost_log}",
            "-semihosting-config", f"enable=on,target=native,chardev=semihost{args}",
            "-icount", f"shift={QEMU_ICOUNT_SHIFT}", "-kernel", str(elf)]


PIL_TIMING_PARTS = ("decode", "validate", "step", "limits", "tick", "encode", "response", "release")


def pil_timing(semihost_log: Path) -> dict | None:
    """The image's last timing line (firmware/app/pil_image.cpp): each part's min and max
    [instructions], the stack's high-water mark and size [bytes] and the release period TIMER0
    is programmed with [us] (0 in lockstep); None if there is none."""
    try:
        lines = [ln.split() for ln in semihost_log.read_text().splitlines() if ln.startswith("pil ")]
    except OSError:
        return None
    if not lines:
        return None
    w = lines[-1]
    out = {}
    try:
        for part in PIL_TIMING_PARTS:
            i = w.index(part)
            out[part] = {"min_instructions": int(w[i + 1]), "max_instructions": int(w[i + 2])}
        i = w.index("stack")
        out["stack_used_bytes"], out["stack_size_bytes"] = int(w[i + 1]), int(w[i + 2])
        out["release_period_us"] = int(w[w.index("period") + 1])
    except (ValueError, IndexError):  # a line cut short when QEMU was stopped
        return None
    return out


def _padded_wrench(values) -> list[float]:
    v = [float(x) for x in values]
    if len(v) > 3:
        raise ValueError(f"a wrench has at most 3 components, got {len(v)}")
    return v + [0.0] * (3 - len(v))


def plant_spec(sc: Scenario, rate_hz: float, duration_s: float, substeps: int, mode: str,
               work: Path, log_path: Path) -> dict:
    """The plant's run spec (host_sim/README.md) of a scenario: its arm, start pose, the step
    forces of the paper's experiments at the measured points, ideal sensors."""
    pts = point_list(sc)
    forces = []
    if any(sc.F_e):
        forces.append({"profile": "step", "t0_s": 0.0, "point": 0, "wrench": _padded_wrench(sc.F_e)})
    off = 0
    for j, vp in enumerate(sc.virtual_points, start=1):
        d = vp.point.dim
        f = sc.F_v[off:off + d]
        off += d
        if any(f):
            forces.append({"profile": "step", "t0_s": 0.0, "point": j, "wrench": _padded_wrench(f)})
    return {
        "arm": arm_dict(sc), "q0_rad": [float(x) for x in sc.q0], "qd0_radps": [0.0] * sc.arm.n,
        "rate_hz": float(rate_hz), "duration_s": float(duration_s), "substeps": int(substeps),
        "points": pts, "forces": forces, "mode": mode,
        "config_path": str(work / "config.lcmbin"), "csv_path": str(work / "plant.csv"),
        "log_path": str(log_path),
    }


def can_make_netns() -> bool:
    """True if `unshare -n` works here (root, or user namespaces allowed)."""
    import shutil
    import subprocess
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        return False
    try:
        r = subprocess.run(["unshare", "-n", "--", "ip", "link", "set", "lo", "up"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return r.returncode == 0


def _kill_and_restart(proc, restart: tuple[float, float], cmd: list[str], **popen):
    """Kill proc (SIGKILL: no final telemetry, no cleanup) restart[0] s from now and start cmd
    at restart[1] s: the new process."""
    import subprocess
    import time
    time.sleep(restart[0])
    proc.kill()
    proc.wait()
    time.sleep(restart[1] - restart[0])
    return subprocess.Popen(cmd, **popen)


def _netns_inner(args: dict) -> int:
    """Inside `unshare -n`: loopback up, multicast routed on lo, the firmware node in the
    background, the plant in the foreground; then stop the node. Exit code: the plant's, or 1
    if the node failed."""
    import signal
    import subprocess
    for cmd in (["ip", "link", "set", "lo", "up"], ["ip", "route", "add", "224.0.0.0/4", "dev", "lo"]):
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            print(f"hil: {' '.join(cmd)} failed: {r.stderr.strip()}", file=sys.stderr)
            return 1
    qemu = None
    if args.get("qemu_cmd"):
        # PIL: QEMU first (its UART socket waits for the bridge), then the bridge as the node.
        import time
        sock = Path(args["qemu_socket"])
        sock.unlink(missing_ok=True)
        # QEMU's I/O thread hands each received byte to its vCPU thread (the UART holds one
        # byte): with all of QEMU's threads on one CPU, and the bridge and the plant on the
        # others, that hand-off takes no cross-CPU wake-up, which doubles the link's
        # throughput (docs/link.md, "Measured").
        cpus = sorted(os.sched_getaffinity(0))
        qemu_cpus = {cpus[-1]} if len(cpus) >= 2 else set(cpus)
        with open(args["qemu_log"], "w") as qemu_log:  # the child keeps its own descriptor
            qemu = subprocess.Popen(args["qemu_cmd"], stdout=qemu_log, stderr=subprocess.STDOUT,
                                    preexec_fn=lambda: os.sched_setaffinity(0, qemu_cpus))
        if len(cpus) >= 2:
            os.sched_setaffinity(0, set(cpus[:-1]))  # this runner, the bridge and the plant
        t_end = time.monotonic() + PIL_SOCKET_WAIT_S
        while not sock.exists() and qemu.poll() is None and time.monotonic() < t_end:
            time.sleep(0.02)
        if not sock.exists():
            print(f"hil: QEMU did not open {sock} (see {args['qemu_log']})", file=sys.stderr)
            qemu.kill()
            qemu.wait()
            return 1
    with open(args["node_log"], "w") as node_err:
        node = subprocess.Popen(args["node_cmd"], stdout=node_err, stderr=subprocess.STDOUT)
        try:
            plant = subprocess.Popen(args["plant_cmd"])
            if args.get("node_restart"):
                # The firmware process: the plant's recovery is what is under test.
                node = _kill_and_restart(node, args["node_restart"], args["node_cmd"],
                                         stdout=node_err, stderr=subprocess.STDOUT)
            if args.get("plant_restart"):
                # The plant, its seq and clock from the start: the firmware's recovery is under
                # test (docs/hil.md, "Restarts"). The first plant logs to its own file; the run
                # is the second's.
                plant = _kill_and_restart(plant, args["plant_restart"], args["plant_cmd_after_restart"])
            rc = plant.wait(timeout=args["timeout_s"])
        except subprocess.TimeoutExpired:
            print(f"hil: the plant did not finish within {args['timeout_s']:g} s", file=sys.stderr)
            plant.kill()
            rc = 1
        finally:
            node.send_signal(signal.SIGTERM)
            try:
                node_rc = node.wait(timeout=NODE_STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                node.kill()
                node_rc = node.wait()
            if qemu is not None:
                qemu.terminate()
                try:
                    qemu.wait(timeout=NODE_STOP_TIMEOUT_S)
                except subprocess.TimeoutExpired:
                    qemu.kill()
                    qemu.wait()
    if node_rc != 0 and rc == 0:
        print(f"hil: the firmware node exited with {node_rc} (see {args['node_log']})", file=sys.stderr)
        rc = 1
    return rc


def read_plant_csv(path: Path, n: int) -> dict[str, np.ndarray]:
    """The plant's trajectory CSV (host_sim/README.md) as columns."""
    import csv
    try:
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
    except OSError as exc:
        raise HilError(f"cannot read the plant's trajectory {path}: {exc}") from None
    if len(rows) < 2:
        raise HilError(f"{path}: no rows (the run did not start?)")
    header = rows[0]
    want = (["t_s"] + [f"q{i}_rad" for i in range(1, n + 1)] + [f"qd{i}_radps" for i in range(1, n + 1)]
            + [f"tau{i}_Nm" for i in range(1, n + 1)]
            + ["status", "faults", "compute_ns", "latency_ns", "command_seq", "fresh", "wake_ns",
               "node_wake_ns"])
    if header != want:
        raise HilError(f"{path}: unexpected header {','.join(header)}")
    data = np.array([[float(x) for x in r] for r in rows[1:] if r], float)
    return {"t": data[:, 0], "q": data[:, 1:1 + n], "qd": data[:, 1 + n:1 + 2 * n],
            "tau": data[:, 1 + 2 * n:1 + 3 * n], "status": data[:, 1 + 3 * n].astype(np.int64),
            "faults": data[:, 2 + 3 * n].astype(np.int64), "compute_ns": data[:, 3 + 3 * n],
            "latency_ns": data[:, 4 + 3 * n], "fresh": data[:, 6 + 3 * n].astype(bool),
            "wake_ns": data[:, 7 + 3 * n], "node_wake_ns": data[:, 8 + 3 * n]}


def run_from_plant(sc: Scenario, rate_hz: float, substeps: int, cols: dict) -> "sim.Run":
    """A sim.Run of the plant's true trajectory (world poses of the points by the reference's
    forward kinematics, for the criteria and plots)."""
    from . import sim
    arm = sc.arm
    q = cols["q"]
    XE = np.array([arm.point_pose(qi, sc.end_effector.point.link, sc.end_effector.point.s_m) for qi in q])
    XV = np.zeros((q.shape[0], len(sc.virtual_points), 3))
    for j, vp in enumerate(sc.virtual_points):
        XV[:, j] = [arm.point_pose(qi, vp.point.link, vp.point.s_m) for qi in q]
    diverged = not (np.all(np.isfinite(cols["tau"])) and np.all(np.abs(cols["qd"]) < sim.DIVERGED_QD_RADPS))
    return sim.Run(scenario=sc, rate_hz=rate_hz, substeps=substeps, t=cols["t"], q=q, qd=cols["qd"],
                   tau=cols["tau"], xe_world=XE, xv_world=XV, diverged=diverged)


def last_telemetry(log_path: Path, build_dir: Path = DEFAULT_BUILD) -> dict | None:
    """The last telemetry_t of the LCM log, as a dict, and the message count per channel.

    The plant records the log, and stops when its last state is answered: in the two-process
    run the firmware node's final telemetry_t (sent when it is stopped) comes later and is not
    in it, so the counters are those of its last periodic telemetry (every 0.1 s of loop time;
    `utime` says when). The one-process run logs the final one."""
    import lcm
    t = lcmtypes(build_dir)
    last = None
    try:
        log = lcm.EventLog(str(log_path), "r")
    except (OSError, IOError) as exc:
        raise HilError(f"cannot read the LCM log {log_path}: {exc}") from None
    channels: dict[str, int] = {}
    for ev in log:
        channels[ev.channel] = channels.get(ev.channel, 0) + 1
        if ev.channel == "MPIC_TELEMETRY":
            last = ev.data
    log.close()
    if last is None:
        return {"channels": channels}
    m = t.telemetry_t.decode(last)
    out = {k: getattr(m, k) for k in m.__slots__}
    out["channels"] = channels
    return out


def run_hil(sc: Scenario, rate_hz: float, duration_s: float, substeps: int, out_dir: Path,
            mode: str = "lockstep", transport: str = "auto", build_dir: Path = DEFAULT_BUILD,
            scalar: str = "fixed", timeout_periods: int = TIMEOUT_PERIODS,
            saturation_steps: int = SATURATION_STEPS, rt_priority: int = 0,
            cpus: str | None = None, faults: dict | None = None,
            node_restart: tuple[float, float] | None = None,
            plant_restart: tuple[float, float] | None = None, target: str | None = None,
            standalone: bool = False):
    """One HIL run of a scenario. Returns (sim.Run of the plant's true trajectory, info dict:
    transport, plant summary (steps/s, latency), the firmware's last telemetry, files).
    rt_priority > 0: both processes ask for SCHED_FIFO at that priority with memory locked;
    cpus ("1", "0,1"): both run on those CPUs (docs/timing.md).
    faults: a fault spec (docs/timing.md, "Faults"): the one-process run with a seeded fault
    link between the plant and the node, the plant on simulated periods; info["fault_link"] holds
    the link's counters. node_restart (kill_s, start_s): the two-process run kills the firmware
    process kill_s [s] of wall clock after the plant starts and starts a new one at start_s.
    plant_restart (kill_s, start_s): the same for the plant; the new plant runs the whole
    duration again and its records are the run's (the first one's LCM log:
    hil/plant_before_restart.lcmlog).
    target ("cortex-m4", "cortex-m3"): processor in the loop, the firmware the PIL image of that
    cross preset under QEMU behind the serial bridge (docs/link.md), lockstep or real time, fixed
    point, in the two-process run; info["target"] names it. standalone: with target, the board
    image built without semihosting (real time from reset, no timing line)."""
    import json
    import subprocess
    if mode not in MODES:
        raise HilError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
    if transport not in TRANSPORTS:
        raise HilError(f"transport must be one of {', '.join(TRANSPORTS)}, got {transport!r}")
    bins = _bins(build_dir)
    for name, p in bins.items():
        if not p.is_file() and (name != "bridge" or target is not None):
            raise HilError(f"{p} is missing: build it with `./tools/mpic build`")
    pil = None
    if target is not None:
        import shutil
        if mode not in ("lockstep", "realtime") or scalar != "fixed" or faults is not None \
                or node_restart is not None:
            raise HilError("processor in the loop runs lockstep or real time, fixed point, without "
                           "faults or a firmware restart")
        if transport == "inproc":
            raise HilError("processor in the loop needs the two-process run (--transport netns, root)")
        if shutil.which(QEMU) is None:
            raise HilError(f"{QEMU} is not installed (./tools/mpic setup installs it)")
        if standalone and mode != "realtime":
            raise HilError("the standalone board image runs in real time from reset: --mode realtime")
        pil = pil_image(target, sc.arm.n, len(sc.virtual_points), build_dir, standalone=standalone)
        transport = "netns"
    if faults is not None:
        if mode != "lockstep" or transport == "netns":
            raise HilError("faults are injected in the one-process run (lockstep node, the plant "
                           "on simulated periods): --transport inproc")
        transport = "inproc"
    netns_ok = can_make_netns()
    if transport == "auto":
        transport = "netns" if netns_ok else "inproc"
        if transport == "inproc":
            print("hil: no private network namespace can be made here (not root?): running the "
                  "plant and the firmware node in one process over memq://", file=sys.stderr)
    if transport == "netns" and not netns_ok:
        raise HilError("cannot make a private network namespace (`unshare -n` failed: root "
                       "needed); use --transport inproc (one process over memq://)")
    for what, restart in (("firmware", node_restart), ("plant", plant_restart)):
        if restart is not None and (transport != "netns" or not (0 < restart[0] < restart[1])):
            raise HilError(f"a {what} restart needs the two-process run (--transport netns) and "
                           "0 < kill time < start time")
    if not (isinstance(rt_priority, int) and 0 <= rt_priority <= 99):
        raise HilError(f"the real-time priority must be 1..99 (0: none), got {rt_priority!r}")
    if transport == "inproc" and mode != "lockstep":
        raise HilError("real-time mode needs two processes in a private network namespace "
                       "(--transport netns, as root); the one-process run is lockstep only")
    out_dir = Path(out_dir).resolve()  # the plant resolves relative spec paths from the spec's directory
    work = out_dir / "hil"
    work.mkdir(parents=True, exist_ok=True)
    log_path = out_dir / "run.lcmlog"  # beside trajectory.csv: replay with lcm-logplayer
    for stale in ("plant.csv", "plant_summary.json", "firmware_node.log", "faults.json", "fault_report.json",
                  "plant_before_restart.lcmlog", "bridge_summary.json", "qemu.log", "semihost.log"):
        (work / stale).unlink(missing_ok=True)
    log_path.unlink(missing_ok=True)
    if not (isinstance(timeout_periods, int) and timeout_periods >= 1):
        raise HilError(f"the state timeout must be >= 1 control period, got {timeout_periods!r}")
    if not (isinstance(saturation_steps, int) and 1 <= saturation_steps <= 10000):
        raise HilError(f"the saturation run must be 1..10000 steps, got {saturation_steps!r}")
    msg = config_message(sc, rate_hz, build_dir=build_dir, timeout_periods=timeout_periods,
                         saturation_steps=saturation_steps)
    (work / "config.lcmbin").write_bytes(msg.encode())
    plant_mode = "lockstep" if mode == "lockstep" else "realtime"
    spec = plant_spec(sc, rate_hz, duration_s, substeps, plant_mode, work, log_path)
    # Two processes in lockstep: both poll without sleeping (one busy core each, yielding to
    # anyone runnable), so no state or command waits for a scheduler wake-up.
    spin = transport == "netns" and mode == "lockstep" and pil is None  # PIL: QEMU needs a core
    spec["spin"] = spin
    spec_path = work / "spec.json"
    spec_path.write_text(json.dumps(spec, indent=2) + "\n")
    n, nv = sc.arm.n, len(sc.virtual_points)
    summary_path = work / "plant_summary.json"
    if transport == "netns":
        node_cmd = [str(bins["node"]), "--joints", str(n), "--virtual", str(nv), "--scalar", scalar,
                    "--lcm-url", NETNS_LCM_URL, "--mode", mode, "--rate", repr(float(rate_hz)),
                    "--max-idle-s", repr(NODE_IDLE_EXIT_S)] + (["--spin"] if spin else [])
        if pil is not None:
            socket = work / "uart0.sock"
            node_cmd = [str(bins["bridge"]), "--serial", f"unix:{socket}", "--lcm-url", NETNS_LCM_URL,
                        "--summary", str(work / "bridge_summary.json"), "--max-idle-s", repr(NODE_IDLE_EXIT_S)]
        plant_cmd = [str(bins["plant"]), str(spec_path), "--lcm-url", NETNS_LCM_URL,
                     "--summary", str(summary_path)]
        rt = (["--rt-priority", str(rt_priority)] if rt_priority > 0 else []) + (["--cpu", cpus] if cpus else [])
        node_cmd += rt
        plant_cmd += rt
        inner = {"node_cmd": node_cmd, "plant_cmd": plant_cmd, "timeout_s": RUN_TIMEOUT_S,
                 "node_log": str(work / "firmware_node.log"), "node_restart": node_restart,
                 "plant_restart": plant_restart}
        if pil is not None:
            inner.update(qemu_cmd=qemu_pil_command(pil[0], pil[1], work / "uart0.sock", work / "semihost.log",
                                                   realtime=mode == "realtime" and not standalone),
                         qemu_socket=str(work / "uart0.sock"), qemu_log=str(work / "qemu.log"))
        if plant_restart is not None:
            first = dict(spec, log_path=str(work / "plant_before_restart.lcmlog"),
                         csv_path=str(work / "plant_before_restart.csv"))
            first_path = work / "spec_before_restart.json"
            first_path.write_text(json.dumps(first, indent=2) + "\n")
            inner["plant_cmd_after_restart"] = plant_cmd
            inner["plant_cmd"] = [plant_cmd[0], str(first_path)] + plant_cmd[2:]
        env = dict(os.environ, PYTHONPATH=str(REPO / "tools"))
        cmd = ["unshare", "-n", "--", sys.executable, "-m", "mpic_ref.hil", "--netns-inner",
               json.dumps(inner)]
    else:
        cmd = [str(bins["hil"]), str(spec_path), "--joints", str(n), "--virtual", str(nv),
               "--scalar", scalar, "--summary", str(summary_path)]
        if faults is not None:
            (work / "faults.json").write_text(json.dumps(faults, indent=2) + "\n")
            cmd += ["--faults", str(work / "faults.json"), "--fault-report", str(work / "fault_report.json")]
        env = None
    import signal
    # Its own process group: on a timeout the whole tree (plant, node) is killed, none orphaned.
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        stdout, stderr = proc.communicate(timeout=RUN_TIMEOUT_S + 30)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        raise HilError(f"the HIL run of {sc.name} did not finish within {RUN_TIMEOUT_S:g} s") from None
    except BaseException:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        raise
    r = subprocess.CompletedProcess(cmd, proc.returncode, stdout, stderr)
    (work / "launcher.log").write_text(r.stdout + r.stderr)
    if r.returncode != 0:
        tail = "\n".join((r.stdout + r.stderr).strip().splitlines()[-8:])
        node_log = work / "firmware_node.log"
        if node_log.is_file():
            tail += "\n" + "\n".join(node_log.read_text().strip().splitlines()[-4:])
        raise HilError(f"the HIL run of {sc.name} failed (exit {r.returncode}):\n{tail}")
    cols = read_plant_csv(work / "plant.csv", n)
    run = run_from_plant(sc, rate_hz, substeps, cols)
    plant_summary = json.loads(summary_path.read_text()) if summary_path.is_file() else {}
    info = {"transport": transport, "lcm_url": NETNS_LCM_URL if transport == "netns" else "memq://",
            "mode": mode, "scalar": scalar, "plant": plant_summary,
            "target": (f"{target} (standalone)" if standalone else target) if target else "host",
            "bridge": (json.loads((work / "bridge_summary.json").read_text())
                       if pil is not None and (work / "bridge_summary.json").is_file() else None),
            "target_timing": pil_timing(work / "semihost.log") if pil is not None else None,
            "telemetry": last_telemetry(log_path, build_dir),
            "fault_link": (json.loads((work / "fault_report.json").read_text())
                       if faults is not None and (work / "fault_report.json").is_file() else None),
            "status_or": int(np.bitwise_or.reduce(cols["status"])) if cols["status"].size else 0,
            "faults_or": int(np.bitwise_or.reduce(cols["faults"])) if cols["faults"].size else 0,
            "files": {"log": str(log_path), **{k: str(work / f) for k, f in (
                ("plant_csv", "plant.csv"), ("spec", "spec.json"), ("config", "config.lcmbin"))}}}
    return run, info


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--netns-inner":
        import json
        sys.exit(_netns_inner(json.loads(sys.argv[2])))
    print("usage: python -m mpic_ref.hil --netns-inner JSON (used by the launcher)", file=sys.stderr)
    sys.exit(2)
