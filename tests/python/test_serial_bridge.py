"""mpic_serial_bridge (host_sim/serial_bridge/, docs/link.md) as a process, against an
independent Python implementation of the link (mpic_ref/link.py: zlib's CRC-32, its own COBS): inside a
private network namespace (udpm:// with ttl=0), the test plays the board on a pty's master side
and a plain LCM peer on the bus. A frame the board writes reaches the LCM peer; a message the
peer publishes on MPIC_STATE reaches the board as a frame; a corrupted frame is dropped; the
bridge's counters say so."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tools"))

from mpic_ref import hil  # noqa: E402

BRIDGE = hil.DEFAULT_BUILD / "host_sim" / "serial_bridge" / "mpic_serial_bridge"
needs_netns = pytest.mark.skipif(not hil.can_make_netns(), reason="no private network namespace (root needed)")

# Runs inside `unshare -n`: the board (pty master) and an LCM peer around the bridge process.
INNER = textwrap.dedent(r'''
    import json, os, pty, select, struct, subprocess, sys, time, tty
    import lcm
    bridge, url, summary, lcm_py, tools = sys.argv[1:6]
    sys.path.insert(0, lcm_py)
    sys.path.insert(0, tools)
    from mpic_ref import link  # the link written from docs/link.md, independent of the C++
    for cmd in (["ip", "link", "set", "lo", "up"], ["ip", "route", "add", "224.0.0.0/4", "dev", "lo"]):
        subprocess.run(cmd, check=True)

    def frame(channel, payload, seq=0):
        return link.frame(link.datagram(seq, channel, payload))

    master, slave = pty.openpty()
    tty.setraw(master)
    name = os.ttyname(slave)
    proc = subprocess.Popen([bridge, "--serial", name, "--lcm-url", url, "--summary", summary])
    lc = lcm.LCM(url)
    got = []
    lc.subscribe("MPIC_COMMAND", lambda ch, data: got.append((ch, data)))
    time.sleep(0.3)
    payload = bytes(range(1, 40)) + b"\0\0" + bytes(300)
    bad = bytearray(frame("MPIC_COMMAND", b"corrupt me", 1))
    bad[10] ^= 0x40  # a channel letter: no zero byte made, the frame stays one
    os.write(master, frame("MPIC_COMMAND", payload, 0) + bytes(bad))
    t_end = time.time() + 3
    while not got and time.time() < t_end:
        lc.handle_timeout(100)
    lc.publish("MPIC_STATE", b"state bytes \0 with a zero")
    lc.publish("MPIC_TELEMETRY", b"not for the board")
    buf = b""
    t_end = time.time() + 3
    while buf.count(b"\0") < 1 and time.time() < t_end:
        r, _, _ = select.select([master], [], [], 0.1)
        if r:
            buf += os.read(master, 4096)
    time.sleep(0.2)
    while select.select([master], [], [], 0.1)[0]:
        buf += os.read(master, 4096)
    frames = [f for f in buf.split(b"\0") if f]
    decoded = []
    for f in frames:
        dgram, crc_ok = link.unframe(f)
        assert crc_ok, "bad CRC from the bridge"
        magic, seq = struct.unpack(">II", dgram[:8])
        ch, _, body = dgram[8:].partition(b"\0")
        decoded.append((magic, ch.decode(), body))
    proc.terminate()
    proc.wait(timeout=5)
    print(json.dumps({"to_lcm": [(c, d.hex()) for c, d in got], "to_board": [(m, c, b.hex()) for m, c, b in decoded],
                      "rc": proc.returncode}))
''')


@pytest.fixture(scope="module")
def bridge_binary():
    if not BRIDGE.is_file():
        pytest.fail(f"{BRIDGE} is missing: build it with `./tools/mpic build`")
    return BRIDGE


@needs_netns
def test_the_bridge_process_relays_between_a_pty_and_lcm(tmp_path, bridge_binary):
    summary = tmp_path / "bridge.json"
    r = subprocess.run(["unshare", "-n", "--", sys.executable, "-c", INNER, str(bridge_binary),
                        "udpm://239.255.76.67:7667?ttl=0", str(summary), str(hil.lcm_python_dir(hil.DEFAULT_BUILD)),
                        str(REPO / "tools")],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout.strip().splitlines()[-1])
    payload = bytes(range(1, 40)) + b"\0\0" + bytes(300)
    assert out["to_lcm"] == [["MPIC_COMMAND", payload.hex()]]  # the corrupted one dropped
    assert out["to_board"] == [[0x4C433032, "MPIC_STATE", b"state bytes \0 with a zero".hex()]]
    assert out["rc"] == 0
    s = json.loads(summary.read_text())
    assert s["packets_to_lcm"] == 1 and s["frames_to_serial"] == 1
    assert s["bad_crc"] + s["bad_cobs"] == 1


def test_bad_command_lines(tmp_path, bridge_binary):
    r = subprocess.run([str(bridge_binary), "--lcm-url", "memq://"], capture_output=True, text=True)
    assert r.returncode == 2 and "missing --serial" in r.stderr
    r = subprocess.run([str(bridge_binary), "--serial", str(tmp_path / "none"), "--lcm-url", "memq://"],
                       capture_output=True, text=True)
    assert r.returncode == 1 and "cannot open" in r.stderr
    r = subprocess.run([str(bridge_binary), "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "usage: mpic_serial_bridge" in r.stdout
