"""The standard SIP (server information packet, ID 0x32/0x33), field for field.

Layout and ARIA's reading of it: arcos-protocol.md §7 (AriaCoda ``src/ArRobot.cpp``
processMotorPacket). Values here are raw protocol integers; ``params`` converts them. Decoding
never raises: bytes missing at the end read as zero, as in ARIA.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

from server.arcos.framing import Packet

SIP_STOPPED = 0x32
SIP_MOVING = 0x33
FLAG_MOTORS_ENABLED = 0x0001
FLAG_SONAR_ENABLED = 0x0002
FLAG_ESTOP = 0x0020

#: Optional trailer groups after the sonar list, in order: (field names, struct format).
_TRAILER: tuple[tuple[tuple[str, ...], str], ...] = (
    (("analog_port", "analog", "digin", "digout"), "<HBBB"),
    (("battery_dv",), "<H"),
    (("charge_state",), "<B"),
    (("rot_vel_x10",), "<h"),
    (("fault_flags",), "<H"),
    (("lat_vel",), "<h"),
    (("temperature_c",), "<b"),
    (("state_of_charge",), "<b"),
    (("uc_time_us",), "<I"),
    (("flags3",), "<I"),
)
_HEAD = struct.Struct("<HHhhhBHhHBb")  # x y th lvel rvel battery stall control flags compass n


@dataclass(frozen=True, slots=True)
class Sip:
    """One SIP in protocol units.

    Args:
        moving: sent as 0x33 (moving) rather than 0x32.
        x: XPOS, 15-bit units of DistConvFactor.
        y: YPOS.
        th: THPOS, signed units of AngleConvFactor.
        left_vel: left wheel speed, VelConvFactor units (mm/s).
        right_vel: right wheel speed.
        battery: battery voltage × 10 in one byte.
        stall_bumpers: bit 0 left stall, bits 1-7 rear bumpers; bit 8 right stall, 9-15 front.
        control: heading set-point, angle units.
        flags: bit 0 motors on, bit 1 sonar on, bit 5 e-stop.
        compass: heading / 2 degrees.
        sonars: (index, range in RangeConvFactor units) of the sonars fired since the last SIP.
        analog_port..flags3: the optional trailer (§7); ``None`` = not sent. Groups are
            positional: sending one sends every earlier one (zeros where ``None``).
    """

    x: int = 0
    y: int = 0
    th: int = 0
    left_vel: int = 0
    right_vel: int = 0
    battery: int = 0
    stall_bumpers: int = 0
    control: int = 0
    flags: int = 0
    compass: int = 0
    sonars: tuple[tuple[int, int], ...] = ()
    moving: bool = False
    analog_port: int | None = None
    analog: int | None = None
    digin: int | None = None
    digout: int | None = None
    battery_dv: int | None = None
    charge_state: int | None = None
    rot_vel_x10: int | None = None
    fault_flags: int | None = None
    lat_vel: int | None = None
    temperature_c: int | None = None
    state_of_charge: int | None = None
    uc_time_us: int | None = None
    flags3: int | None = None

    @property
    def left_stalled(self) -> bool:
        """The left motor stalled."""
        return bool(self.stall_bumpers & 0x0001)

    @property
    def right_stalled(self) -> bool:
        """The right motor stalled."""
        return bool(self.stall_bumpers & 0x0100)

    @property
    def rear_bumpers(self) -> int:
        """Rear bumper switch bits (bit 0 = first switch)."""
        return (self.stall_bumpers >> 1) & 0x7F

    @property
    def front_bumpers(self) -> int:
        """Front bumper switch bits."""
        return (self.stall_bumpers >> 9) & 0x7F


def encode_sip(sip: Sip) -> bytes:
    """The SIP on the wire."""
    if not 0 <= len(sip.sonars) <= 70:
        raise ValueError(f"a SIP holds at most 70 sonar readings; got {len(sip.sonars)}")
    out = bytearray(
        _HEAD.pack(
            sip.x & 0xFFFF,
            sip.y & 0xFFFF,
            sip.th,
            sip.left_vel,
            sip.right_vel,
            sip.battery,
            sip.stall_bumpers & 0xFFFF,
            sip.control,
            sip.flags & 0xFFFF,
            sip.compass,
            len(sip.sonars),
        )
    )
    for index, rng in sip.sonars:
        out += struct.pack("<bH", index, rng)
    groups = [tuple(getattr(sip, n) for n in names) for names, _ in _TRAILER]
    last = max((i for i, g in enumerate(groups) if any(v is not None for v in g)), default=-1)
    for (_, fmt), values in zip(_TRAILER[: last + 1], groups, strict=False):
        out += struct.pack(fmt, *(0 if v is None else v for v in values))
    return Packet(SIP_MOVING if sip.moving else SIP_STOPPED, bytes(out)).encode()


def is_sip(packet_id: int) -> bool:
    """ARIA treats any 0x3X packet as the SIP for timing; 0x32/0x33 carry motor state."""
    return packet_id in (SIP_STOPPED, SIP_MOVING)


def decode_sip(packet: Packet) -> Sip:
    """Decode a SIP; short packets read as zeros past their end, like ARIA."""
    p = packet.payload
    head = _HEAD.unpack(p[: _HEAD.size].ljust(_HEAD.size, b"\0"))
    x, y, th, lv, rv, batt, stall, control, flags, compass, n = head
    pos = _HEAD.size
    sonars = []
    for _ in range(max(0, n)):
        if len(p) - pos < 3:
            break
        sonars.append(struct.unpack_from("<bH", p, pos))
        pos += 3
    trailer: dict[str, int] = {}
    for names, fmt in _TRAILER:
        if pos >= len(p):
            break
        size = struct.calcsize(fmt)
        values = struct.unpack(fmt, p[pos : pos + size].ljust(size, b"\0"))
        trailer.update(zip(names, values, strict=True))
        pos += size
    return Sip(
        x=x & 0x7FFF,
        y=y & 0x7FFF,
        th=th,
        left_vel=lv,
        right_vel=rv,
        battery=batt,
        stall_bumpers=stall,
        control=control,
        flags=flags,
        compass=compass,
        sonars=tuple((int(i), int(r)) for i, r in sonars),
        moving=packet.id == SIP_MOVING,
        **trailer,
    )
