"""The serial link of docs/link.md in Python, written from its description (independent of the
firmware's C++ in mpic/link/): LCM's small-message datagram, canonical COBS, frames of
COBS(datagram + CRC-32 of the datagram, little-endian) and a zero byte, with zlib's CRC-32.
Used by the tests that play a board against the bridge and by the fuzzers' seed corpus."""
from __future__ import annotations

import struct
import zlib

LCM_SHORT_MAGIC = 0x4C433032  # "LC02"


def cobs_encode(data: bytes) -> bytes:
    """Canonical COBS: a block ends at a zero byte or after 254 non-zero bytes; a full block is
    followed by a new one only if more data follows."""
    out, block = bytearray(), bytearray()
    for i, b in enumerate(data):
        if b == 0:
            out += bytes([len(block) + 1]) + block
            block = bytearray()
        else:
            block.append(b)
            if len(block) == 254:
                out += bytes([255]) + block
                block = bytearray()
                if i + 1 == len(data):
                    return bytes(out)
    return bytes(out + bytes([len(block) + 1]) + block)


def cobs_decode(data: bytes) -> bytes:
    out, i = bytearray(), 0
    while i < len(data):
        code = data[i]
        out += data[i + 1:i + code]
        i += code
        if code != 0xFF and i < len(data):
            out.append(0)
    return bytes(out)


def datagram(seq: int, channel: str, payload: bytes) -> bytes:
    """LCM's small-message datagram: magic, sequence number (big-endian), channel, 0, payload."""
    return struct.pack(">II", LCM_SHORT_MAGIC, seq) + channel.encode() + b"\0" + payload


def frame(packet: bytes) -> bytes:
    """The frame of a packet on the line."""
    return cobs_encode(packet + struct.pack("<I", zlib.crc32(packet))) + b"\0"


def unframe(encoded: bytes) -> tuple[bytes, bool]:
    """(packet, CRC good) of a frame's bytes without its zero byte."""
    raw = cobs_decode(encoded)
    packet, crc = raw[:-4], struct.unpack("<I", raw[-4:])[0]
    return packet, zlib.crc32(packet) == crc
