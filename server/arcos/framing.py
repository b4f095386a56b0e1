"""ARCOS packet framing: header, count, checksum, and a resynchronising stream parser.

Wire format (arcos-protocol.md §2, from AriaCoda ``src/ArRobotPacket.cpp``):
``FA FB COUNT ID payload… CK_HI CK_LO`` where COUNT counts ID, payload and the two checksum
bytes. The checksum sums the covered bytes (ID..payload) as big-endian 16-bit words, XORs an
odd trailing byte into the low byte, and is sent big-endian. Everything else is little-endian.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

HEADER = b"\xfa\xfb"
#: COUNT is one byte, so a packet body (ID + payload) is at most 253 bytes.
MAX_BODY = 253
#: The smallest legal COUNT: an ID and the two checksum bytes.
MIN_COUNT = 3


def checksum(body: bytes) -> int:
    """ARCOS checksum of ``body`` (ID + payload)."""
    even = len(body) & ~1
    total = sum(struct.unpack(f">{even // 2}H", body[:even])) & 0xFFFF
    if len(body) & 1:
        total ^= body[-1]
    return total


@dataclass(frozen=True, slots=True)
class Packet:
    """One packet: its ID (command number or packet type) and the payload after the ID."""

    id: int
    payload: bytes = b""

    def encode(self) -> bytes:
        """The packet as it goes on the wire."""
        return frame(bytes([self.id]) + self.payload)


def frame(body: bytes) -> bytes:
    """Frame ``body`` (ID + payload) with header, count and checksum."""
    if not 1 <= len(body) <= MAX_BODY:
        raise ValueError(f"a packet body holds 1..{MAX_BODY} bytes (ID + payload); got {len(body)}")
    c = checksum(body)
    return HEADER + bytes([len(body) + 2]) + body + bytes([c >> 8, c & 0xFF])


@dataclass
class ParserStats:
    """What the parser has seen; every input byte ends up in exactly one of the counters
    ``packet_bytes``/``garbage_bytes`` or is still pending."""

    bytes_in: int = 0
    packets: int = 0
    packet_bytes: int = 0
    garbage_bytes: int = 0
    bad_checksums: int = 0
    bad_counts: int = 0
    truncated: int = 0


class StreamParser:
    """Turns a byte stream into packets; never raises on any input.

    It hunts for ``FA FB``; when a candidate's checksum fails (or its COUNT is impossible, or
    it is abandoned as truncated) it drops only the candidate's first byte and hunts again, so
    a valid packet hidden inside a bogus candidate's span is still found.
    """

    def __init__(self) -> None:
        self._buf = bytearray()
        self.stats = ParserStats()

    @property
    def pending(self) -> int:
        """Bytes held back waiting for the rest of a packet."""
        return len(self._buf)

    def feed(self, data: bytes) -> list[Packet]:
        """Add received bytes; return the complete valid packets, in order."""
        self.stats.bytes_in += len(data)
        self._buf += data
        return self._drain()

    def expire(self) -> list[Packet]:
        """Give up on a partial packet (the peer went quiet, as ARIA does after 100 ms).

        Drops the stale candidate's first byte and returns any packets found behind it.
        """
        if not self._buf:
            return []
        self.stats.truncated += 1
        self._skip(1)
        return self._drain()

    def finish(self) -> list[Packet]:
        """End of stream: recover every packet still findable in the pending bytes."""
        out: list[Packet] = []
        while self._buf:
            out += self.expire()
        return out

    def _skip(self, n: int) -> None:
        self.stats.garbage_bytes += n
        del self._buf[:n]

    def _drain(self) -> list[Packet]:
        out: list[Packet] = []
        buf = self._buf
        while True:
            start = buf.find(HEADER)
            if start < 0:
                # keep a trailing FA: it may be the first half of the next header
                keep = 1 if buf[-1:] == b"\xfa" else 0
                self._skip(len(buf) - keep)
                return out
            if start:
                self._skip(start)
            if len(buf) < 3:
                return out
            count = buf[2]
            if count < MIN_COUNT:
                self.stats.bad_counts += 1
                self._skip(1)
                continue
            end = 3 + count
            if len(buf) < end:
                return out
            body = bytes(buf[3 : end - 2])
            if checksum(body) != (buf[end - 2] << 8 | buf[end - 1]):
                self.stats.bad_checksums += 1
                self._skip(1)
                continue
            out.append(Packet(body[0], body[1:]))
            self.stats.packets += 1
            self.stats.packet_bytes += end
            del buf[:end]
