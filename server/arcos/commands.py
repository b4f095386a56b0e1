"""ARCOS client→server commands: the command table and the argument encodings.

Numbers: AriaCoda ``include/Aria/ArCommands.h`` (arcos-protocol.md §5). Argument types:
``src/ArRobotPacketSender.cpp`` (§2.2): INTARG 0x3B + uint16 LE for v ≥ 0, NINTARG 0x1B +
uint16 LE of |v| for v < 0 (sign and magnitude, not two's complement), STRARG 0x2B.
Arguments are in protocol units (mm, mm/s, degrees); SI conversion lives in ``params``.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

from server.arcos.framing import Packet

INTARG = 0x3B
NINTARG = 0x1B
STRARG = 0x2B


class Cmd(IntEnum):
    """Command numbers. 0/1/2 are SYNC0/1/2 before OPEN and PULSE/OPEN/CLOSE after it."""

    SYNC0 = 0
    PULSE = 0
    SYNC1 = 1
    OPEN = 1
    SYNC2 = 2
    CLOSE = 2
    POLLING = 3
    ENABLE = 4
    SETA = 5
    SETV = 6
    SETO = 7
    MOVE = 8
    ROTATE = 9
    SETRV = 10
    VEL = 11
    HEAD = 12
    DHEAD = 13
    SAY = 15
    JOYINFO = 17
    CONFIG = 18
    ENCODER = 19
    SETRVDIR = 20
    RVEL = 21
    DCHEAD = 22
    SETRA = 23
    IMUREQUEST = 26
    SONAR = 28
    STOP = 29
    DIGOUT = 30
    LEGACY_LASER_POWER = 31
    VEL2 = 32
    GRIPPER = 33
    ADSEL = 35  # also SRISim laser enable (§6.3)
    GRIPPERVAL = 36  # also SRISim laser start angle
    GRIPPERPACREQUEST = 37  # also SRISim laser end angle
    SIM_LASER_INCREMENT = 38
    IOREQUEST = 40
    PTUPOS = 41
    TTY2 = 42
    GETAUX = 43
    BUMPSTALL = 44
    TCM2 = 45
    JOYDRIVE = 47
    MOVINGBLINK = 49
    HOSTBAUD = 50
    AUX1BAUD = 51
    AUX2BAUD = 52
    ESTOP = 55
    ESTALL = 56
    GYRO = 58
    TTY4 = 60
    GETAUX3 = 61
    BATTERYINFO = 62  # old SRISim's "exit": a simulator must NOT exit on it
    CALCOMP = 65
    TTY3 = 66
    GETAUX2 = 67
    SOUND = 90
    PLAYLIST = 91
    SOUNDTOG = 92
    POWER_PC = 95
    POWER_LRF = 96
    POWER_5V = 97
    POWER_12V = 98
    LATVEL = 110
    LATACCEL = 113
    RECENTERWHEELS = 120
    ACCELINFO = 123
    TORQUEINFO = 124
    POWER_AUX_PC = 125
    POWER_TOUCHSCREEN = 126
    POWER_PTZ = 127
    POWER_AUDIO = 128
    POWER_LRF2 = 129
    HEADINGINFO = 149
    ROTVEL_CLOSEDLOOP_ENABLE = 150
    SIM_SET_POSE = 224
    SIM_RESET = 225
    SIM_MODEL_CONFIG = 226
    SIM_DEVICE_DATA = 229
    SIM_LRF_ENABLE = 230
    SIM_LRF_SET_FOV_START = 231
    SIM_LRF_SET_FOV_END = 232
    SIM_LRF_SET_RES = 233
    SIM_CTRL = 236
    SIM_STAT = 237
    SIM_MESSAGE = 238
    SIM_EXIT = 239
    BATTEST = 250
    POWERONLIKE_RESET = 253


#: VEL2 carries each wheel as a signed byte; ARIA clips to ±128, which overflows (§5.2),
#: so we clip to ±127.
VEL2_MAX_UNITS = 127
INT_MIN, INT_MAX = -32768, 32767


@dataclass(frozen=True, slots=True)
class Command:
    """A decoded command: its number and argument (``None``, an int, or STRARG bytes).

    Args:
        number: the command number (see :class:`Cmd`).
        arg: ``None`` (no argument), ``int`` (INTARG/NINTARG), or ``bytes`` (everything after
            the 0x2B type byte; see :meth:`text`).
        malformed: the argument type byte was unknown or the int was cut short.
    """

    number: int
    arg: int | bytes | None = None
    malformed: bool = False

    @property
    def int_arg(self) -> int | None:
        """The int argument, or ``None`` when there is none."""
        return self.arg if isinstance(self.arg, int) else None

    def text(self) -> str:
        """A STRARG string: length byte, then that many characters (a trailing NUL dropped)."""
        if not isinstance(self.arg, bytes) or not self.arg:
            return ""
        n = self.arg[0]
        return self.arg[1 : 1 + n].split(b"\0", 1)[0].decode("latin-1")

    def two_bytes(self) -> tuple[int, int]:
        """A two-byte argument (VEL2, DIGOUT, PTUPOS): (high, low) as unsigned bytes."""
        w = (self.int_arg or 0) & 0xFFFF
        return w >> 8, w & 0xFF

    def vel2_units(self) -> tuple[int, int]:
        """VEL2's (left, right) wheel speeds in signed Vel2Divisor units (high byte = left)."""
        high, low = self.two_bytes()
        return high - 256 if high > 127 else high, low - 256 if low > 127 else low


def encode_command(number: int, arg: int | None = None) -> bytes:
    """A command with no argument or an int argument (sign and magnitude)."""
    if arg is None:
        return Packet(number).encode()
    if not INT_MIN <= arg <= INT_MAX:
        raise ValueError(f"command {number}: int argument {arg} is outside {INT_MIN}..{INT_MAX}")
    kind = INTARG if arg >= 0 else NINTARG
    return Packet(number, bytes([kind]) + abs(arg).to_bytes(2, "little")).encode()


def encode_str_command(number: int, text: str) -> bytes:
    """A string command as ARIA's comStr sends it: 0x2B, length, characters, NUL."""
    raw = text.encode("latin-1")
    if len(raw) > 199:
        raise ValueError(f"command {number}: strings are at most 199 characters; got {len(raw)}")
    return Packet(number, bytes([STRARG, len(raw)]) + raw + b"\0").encode()


def encode_data_command(number: int, data: bytes) -> bytes:
    """Raw data after 0x2B with no length byte (ARIA's comDataN)."""
    return Packet(number, bytes([STRARG]) + data).encode()


def encode_two_bytes(number: int, high: int, low: int) -> bytes:
    """ARIA's com2Bytes: (high << 8) + low as a signed 16-bit int, sent as INT/NINTARG."""
    w = ((high & 0xFF) << 8) | (low & 0xFF)
    return encode_command(number, w - 0x10000 if w > INT_MAX else w)


def encode_vel2(left_units: int, right_units: int) -> bytes:
    """VEL2 with wheel speeds in Vel2Divisor units, clipped to ±127 (left = high byte)."""

    def clip(u: int) -> int:
        return max(-VEL2_MAX_UNITS, min(VEL2_MAX_UNITS, u))

    return encode_two_bytes(Cmd.VEL2, clip(left_units), clip(right_units))


def decode_command(packet: Packet) -> Command:
    """Decode a client→server packet; never raises (odd arguments are flagged malformed)."""
    p = packet.payload
    if not p:
        return Command(packet.id)
    kind = p[0]
    if kind in (INTARG, NINTARG):
        if len(p) < 3:
            return Command(packet.id, None, malformed=True)
        value = p[1] | p[2] << 8
        return Command(packet.id, value if kind == INTARG else -value)
    if kind == STRARG:
        return Command(packet.id, bytes(p[1:]))
    return Command(packet.id, bytes(p), malformed=True)
