"""The fuzzers' seed corpus (tests/fuzz/CMakeLists.txt), generated at build time into
OUT/<fuzzer>/: the image's messages of the paper's scenarios (each scenario's configuration,
states at its start posture with and without forces, the operator's requests) as payloads,
as LCM small-message datagrams and as serial-link frames (COBS of datagram + CRC-32,
little-endian, and a zero byte: docs/link.md, an implementation of its own: zlib's CRC-32),
and binary64 edges with formats. Deterministic: the same bytes on every run.

usage: python make_corpus.py OUT   (PYTHONPATH=tools, after the host build: the LCM types)"""
from __future__ import annotations

import struct
import sys
from pathlib import Path

from mpic_ref import hil, scenarios
from mpic_ref.link import datagram, frame

def messages() -> list[tuple[int, str, bytes]]:
    """(selector of fuzz_messages.cpp, channel, payload) of every seed message."""
    t = hil.lcmtypes()
    out = []
    for seq, name in enumerate(scenarios.SCENARIOS, start=1):
        sc = scenarios.get(name)
        out.append((1, "MPIC_CONFIG", hil.config_message(sc, 1000.0, seq=seq).encode()))
        for k, forces in enumerate((False, True)):
            m = t.joint_state_t()
            m.utime, m.seq, m.num_joints = 1000 * (k + 1), k + 1, sc.arm.n
            m.q_rad = list(sc.q0) + [0.0] * (6 - sc.arm.n)
            m.qd_radps = [0.1 * (j + 1) for j in range(sc.arm.n)] + [0.0] * (6 - sc.arm.n)
            m.fe_valid, m.fe = forces, [2.0, -1.0, 0.0] if forces else [0.0] * 3
            m.num_virtual = len(sc.virtual_points)
            m.fv_valid = [forces and i < m.num_virtual for i in range(2)]
            m.fv = [[1.0, 0.5, 0.0] if forces and i < m.num_virtual else [0.0] * 3 for i in range(2)]
            out.append((0, "MPIC_STATE", m.encode()))
    for request in range(3):
        m = t.mode_command_t()
        m.utime, m.seq, m.request = 5000, request + 1, request
        out.append((2, "MPIC_MODE", m.encode()))
    return out


def binary64_seeds() -> list[bytes]:
    xs = [0.0, -0.0, 0.5, -0.5, 1.0, -1.0, 0.49999999999999994, 2.0 ** -1074, 2.0 ** -1022,
          1.7976931348623157e308, float("inf"), float("-inf"), float("nan"), 16.0, -16.0,
          (2 ** 29 - 1) / 2 ** 25, (2 ** 29 - 0.5) / 2 ** 25, 3.14159, 1e-9]
    return [struct.pack("<d", x) + bytes([f]) for x in xs for f in (0, 14, 22, 25, 29)]


def main(out: Path) -> int:
    files: dict[str, list[bytes]] = {"messages": [], "packet": [], "frame": [], "binary64": binary64_seeds()}
    for i, (selector, channel, payload) in enumerate(messages()):
        files["messages"].append(bytes([selector]) + payload)
        d = datagram(i, channel, payload)
        files["packet"].append(d)
        files["frame"].append(frame(d))
    # Frames back to back, and after junk (the decoder resynchronises at a zero byte).
    files["frame"].append(b"".join(files["frame"][:3]))
    files["frame"].append(b"\x11\x22\x33\x00" + files["frame"][0])
    for name, seeds in files.items():
        d = out / name
        d.mkdir(parents=True, exist_ok=True)
        for old in d.glob("seed_*"):
            old.unlink()
        for i, data in enumerate(seeds):
            (d / f"seed_{i:03d}").write_bytes(data)
    (out / "stamp").write_text("".join(f"{k} {len(v)}\n" for k, v in files.items()))
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    sys.exit(main(Path(sys.argv[1])))
