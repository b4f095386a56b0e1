"""The CONFIG packet (ID 0x20, the reply to command 18), all 67 fields in order.

Field order and types: arcos-protocol.md §8.1 (AriaCoda ``src/ArRobotConfigPacketReader.cpp``).
Strings are NUL-terminated, integers little-endian, values in protocol units (mm, mm/s, °/s).
Anything past the end of a packet reads as 0 or "" (the high-temperature field as −128).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, fields

from server.arcos.framing import Packet
from server.arcos.packets import CONFIG_ID, cstring, read_cstrings


@dataclass(frozen=True, slots=True)
class ArcosConfig:
    """Robot configuration as the firmware (or simulator) reports it. Units: mm, mm/s, °/s."""

    robot_type: str = ""
    subtype: str = ""
    serial_number: str = ""
    reserved: int = 0
    rot_vel_top: int = 0
    trans_vel_top: int = 0
    rot_accel_top: int = 0
    trans_accel_top: int = 0
    pwm_max: int = 0
    name: str = ""
    sip_cycle_ms: int = 0
    host_baud: int = 0
    aux1_baud: int = 0
    has_gripper: int = 0
    front_sonar: int = 0
    rear_sonar: int = 0
    low_battery_dv: int = 0
    rev_count: int = 0
    watchdog_ms: int = 0
    normal_mpacs: int = 0
    stall_val: int = 0
    stall_count: int = 0
    joy_vel: int = 0
    joy_rot_vel: int = 0
    rot_vel_max: int = 0
    trans_vel_max: int = 0
    rot_accel: int = 0
    rot_decel: int = 0
    rot_kp: int = 0
    rot_kv: int = 0
    rot_ki: int = 0
    trans_accel: int = 0
    trans_decel: int = 0
    trans_kp: int = 0
    trans_kv: int = 0
    trans_ki: int = 0
    front_bumpers: int = 0
    rear_bumpers: int = 0
    has_charger: int = 0
    sonar_cycle_ms: int = 0
    reset_baud: int = 0
    gyro_type: int = 0
    drift_factor: int = 0
    aux2_baud: int = 0
    aux3_baud: int = 0
    ticks_mm: int = 0
    shutdown_dv: int = 0
    firmware_version: str = ""
    gyro_cw: int = 0
    gyro_ccw: int = 0
    kinematics_delay_ms: int = 0
    lat_vel_top: int = 0
    lat_accel_top: int = 0
    lat_vel_max: int = 0
    lat_accel: int = 0
    lat_decel: int = 0
    powerbot_charge_threshold: int = 0
    pdb_port: int = 0
    gyro_rate_limit: int = 0
    high_temp_shutdown: int = -128
    power_bits: int = 0
    battery_type: int = 0
    soc_low: int = 0
    soc_shutdown: int = 0
    bootloader_version: str = ""
    config_flags: int = 0
    gyro_fw_version: int = 0

    @property
    def is_sim(self) -> bool:
        """Serial number ``SIM`` marks a simulator (``src/ArRobotConnector.cpp``)."""
        return self.serial_number.upper() == "SIM"


#: Wire type of each field, in order (struct codes; "s" = C string), §8.1 numbers by line.
FIELD_CODES: str = (
    "sssB"
    "HHHHH"
    "s"
    "BBB"
    "HHB"
    "HHH"
    "B"
    "HHHH"  # 1-24
    "HHHH"
    "HHH"
    "HHHHH"  # 25-36
    "BBBBBB"
    "h"
    "BB"
    "HH"
    "s"
    "HH"
    "B"  # 37-51
    "HHHHH"
    "H"
    "B"
    "H"
    "b"
    "H"
    "B"
    "HH"
    "s"
    "I"
    "h"  # 52-67
)
_NAMES = tuple(f.name for f in fields(ArcosConfig))
assert len(FIELD_CODES) == len(_NAMES) == 67, "CONFIG field table out of step"


def encode_config(config: ArcosConfig, n_fields: int = 67) -> bytes:
    """The CONFIG packet, optionally cut after its first ``n_fields`` fields."""
    out = bytearray()
    for name, code in zip(_NAMES[:n_fields], FIELD_CODES, strict=False):
        value = getattr(config, name)
        out += cstring(value) if code == "s" else struct.pack("<" + code, value)
    return Packet(CONFIG_ID, bytes(out)).encode()


def decode_config(packet: Packet) -> ArcosConfig:
    """Read a CONFIG packet; never raises (short packets leave the defaults)."""
    p, pos = packet.payload, 0
    values: dict[str, int | str] = {}
    for name, code in zip(_NAMES, FIELD_CODES, strict=True):
        if pos >= len(p):
            break
        if code == "s":
            (text,), used = read_cstrings(p[pos:], 1)
            values[name] = text
            pos += used
        else:
            size = struct.calcsize(code)
            (values[name],) = struct.unpack("<" + code, p[pos : pos + size].ljust(size, b"\0"))
            pos += size
    return ArcosConfig(**values)  # type: ignore[arg-type]
