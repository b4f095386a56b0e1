"""Small server→client packets (SYNC2 identity, ENCODER, IO) and the SIM_SET_POSE payload.

Layouts: arcos-protocol.md §3.1 step 3 (SYNC2), §8.2 (ENCODER 0x90), §8.3 (IO 0xF0), §6.1
(SIM_SET_POSE). Decoders never raise; missing bytes read as zero.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

from server.arcos.commands import Cmd
from server.arcos.framing import Packet

ENCODER_ID = 0x90
IO_ID = 0xF0
CONFIG_ID = 0x20
RESET_IDS = (0xFF, 0xFE)


def read_cstrings(data: bytes, count: int) -> tuple[list[str], int]:
    """Read ``count`` NUL-terminated strings; return them and the offset after the last."""
    out, pos = [], 0
    for _ in range(count):
        end = data.find(b"\0", pos)
        if end < 0:
            end = len(data)
        out.append(data[pos:end].decode("latin-1"))
        pos = min(len(data), end + 1)
    return out, pos


def cstring(text: str) -> bytes:
    """A NUL-terminated latin-1 string."""
    return text.encode("latin-1") + b"\0"


@dataclass(frozen=True, slots=True)
class Identity:
    """What SYNC2's reply says: robot name, class (type) and subclass (subtype)."""

    name: str
    type: str
    subtype: str

    def encode(self) -> bytes:
        """The SYNC2 reply packet."""
        return Packet(
            Cmd.SYNC2, cstring(self.name) + cstring(self.type) + cstring(self.subtype)
        ).encode()

    @staticmethod
    def decode(packet: Packet) -> Identity:
        """Read a SYNC2 reply; ARIA lowercases the subtype."""
        (name, kind, sub), _ = read_cstrings(packet.payload, 3)
        return Identity(name, kind, sub.lower())


#: The SYNC2 identity of a MobileSim P3-DX (name inferred from ARIA's checks, §6.2 and §13).
MOBILESIM_P3DX = Identity("MobileSim", "Pioneer", "p3dx")


@dataclass(frozen=True, slots=True)
class EncoderCounts:
    """An ENCODER packet: raw left and right encoder ticks."""

    left: int
    right: int

    def encode(self) -> bytes:
        """The 0x90 packet."""
        return Packet(ENCODER_ID, struct.pack("<ii", self.left, self.right)).encode()

    @staticmethod
    def decode(packet: Packet) -> EncoderCounts:
        """Read a 0x90 packet."""
        left, right = struct.unpack("<ii", packet.payload[:8].ljust(8, b"\0"))
        return EncoderCounts(left, right)


@dataclass(frozen=True, slots=True)
class IoState:
    """An IO packet: digital inputs, digital outputs (bytes) and analog inputs (u16)."""

    digital_in: tuple[int, ...] = ()
    digital_out: tuple[int, ...] = ()
    analog: tuple[int, ...] = ()

    def encode(self) -> bytes:
        """The 0xF0 packet."""
        body = bytes([len(self.digital_in), *self.digital_in])
        body += bytes([len(self.digital_out), *self.digital_out])
        body += bytes([len(self.analog)]) + struct.pack(f"<{len(self.analog)}H", *self.analog)
        return Packet(IO_ID, body).encode()

    @staticmethod
    def decode(packet: Packet) -> IoState:
        """Read a 0xF0 packet (counts are trusted only as far as the bytes go)."""
        p, pos = packet.payload, 0

        def take_bytes() -> tuple[int, ...]:
            nonlocal pos
            n = p[pos] if pos < len(p) else 0
            values = tuple(p[pos + 1 : pos + 1 + n])
            pos = min(len(p), pos + 1 + n)
            return values

        din, dout = take_bytes(), take_bytes()
        n = p[pos] if pos < len(p) else 0
        raw = p[pos + 1 : pos + 1 + 2 * n]
        analog = struct.unpack(f"<{len(raw) // 2}H", raw[: len(raw) // 2 * 2])
        return IoState(din, dout, tuple(analog))


@dataclass(frozen=True, slots=True)
class SimPose:
    """SIM_SET_POSE's argument: x, y in mm and θ in degrees (the simulator's true pose)."""

    x_mm: int
    y_mm: int
    th_deg: int

    def encode(self) -> bytes:
        """The SIM_SET_POSE command as ArSimUtil builds it: a pad byte, then three int32."""
        return Packet(
            Cmd.SIM_SET_POSE, b"\0" + struct.pack("<iii", self.x_mm, self.y_mm, self.th_deg)
        ).encode()

    @staticmethod
    def decode(packet: Packet) -> SimPose | None:
        """Read SIM_SET_POSE; ``None`` if it is not the 13-byte form."""
        if len(packet.payload) < 13:
            return None
        return SimPose(*struct.unpack_from("<iii", packet.payload, 1))
