"""SIP, CONFIG and ARIA's odometry wrap rules."""

import math
from dataclasses import fields, replace

import pytest
from hypothesis import given
from hypothesis import strategies as st

from core.errors import RobotLinkError
from core.geometry import Pose, angle_diff
from server.arcos.config import FIELD_CODES, ArcosConfig, decode_config, encode_config
from server.arcos.framing import Packet, StreamParser
from server.arcos.odometry import OdometryTracker, unwrap_delta
from server.arcos.params import (
    FIRMWARE_ANGLE_CONV,
    P3DX_PARAMS,
    P3DX_SH_PARAMS,
    ArcosParams,
    params_for,
)
from server.arcos.sip import Sip, decode_sip, encode_sip
from server.arcos.state import state_from_sip


def parse_one(data: bytes) -> Packet:
    (packet,) = StreamParser().feed(data)
    return packet


def test_the_docs_minimal_sip_byte_for_byte() -> None:
    sip = Sip(x=1000, battery=130, flags=1, sonars=((3, 1500),))
    wire = bytes.fromhex(
        "FA FB 19 32 E8 03 00 00 00 00 00 00 00 00 82 00 00 00 00 01 00 00 01 03 DC 05 3B 42"
    )
    assert encode_sip(sip) == wire
    assert decode_sip(parse_one(wire)) == sip
    state = state_from_sip(sip, P3DX_PARAMS, Pose(), Pose(), {}, 1, 0.0)
    assert state.battery_v == pytest.approx(13.0) and state.motors_enabled
    assert state.sonars[0].index == 3 and state.sonars[0].range_m == pytest.approx(1.5)
    assert state.sonars[0].sensor_pose == Pose(0.166, 0.027, math.radians(10))


u15, s16, u16 = st.integers(0, 0x7FFF), st.integers(-32768, 32767), st.integers(0, 0xFFFF)
TRAILER = (
    ("analog_port", u16), ("analog", st.integers(0, 255)), ("digin", st.integers(0, 255)),
    ("digout", st.integers(0, 255)), ("battery_dv", u16), ("charge_state", st.integers(0, 255)),
    ("rot_vel_x10", s16), ("fault_flags", u16), ("lat_vel", s16),
    ("temperature_c", st.integers(-128, 127)), ("state_of_charge", st.integers(-128, 127)),
    ("uc_time_us", st.integers(0, 2**32 - 1)), ("flags3", st.integers(0, 2**32 - 1)),
)  # fmt: skip
GROUP_ENDS = (0, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13)  # trailer fields present: groups are whole


@st.composite
def sips(draw: st.DrawFn) -> Sip:
    n_trailer = draw(st.sampled_from(GROUP_ENDS))
    extra = {name: draw(strat) for name, strat in TRAILER[:n_trailer]}
    return Sip(
        x=draw(u15), y=draw(u15), th=draw(s16), left_vel=draw(s16), right_vel=draw(s16),
        battery=draw(st.integers(0, 255)), stall_bumpers=draw(u16), control=draw(s16),
        flags=draw(u16), compass=draw(st.integers(0, 255)),
        sonars=tuple(draw(st.lists(st.tuples(st.integers(-128, 127), u16), max_size=16))),
        moving=draw(st.booleans()), **extra,
    )  # fmt: skip


@given(sips())
def test_every_sip_round_trips(sip: Sip) -> None:
    assert decode_sip(parse_one(encode_sip(sip))) == sip


@given(sips(), st.integers(0, 80))
def test_a_cut_sip_decodes_without_raising(sip: Sip, cut: int) -> None:
    packet = Packet(0x32, parse_one(encode_sip(sip)).payload[:cut])
    short = decode_sip(packet)
    assert len(short.sonars) <= len(sip.sonars)


def test_trailer_groups_are_positional() -> None:
    sip = Sip(rot_vel_x10=-123)  # sending group d sends a-c as zeros
    back = decode_sip(parse_one(encode_sip(sip)))
    assert back.rot_vel_x10 == -123 and back.battery_dv == 0 and back.fault_flags is None


def test_stall_and_bumper_bits() -> None:
    sip = Sip(stall_bumpers=0b0000_0101_0000_0110)
    assert not sip.left_stalled and sip.right_stalled
    assert sip.rear_bumpers == 0b011 and sip.front_bumpers == 0b10


@st.composite
def configs(draw: st.DrawFn) -> ArcosConfig:
    text = st.text(st.characters(min_codepoint=1, max_codepoint=255), max_size=12)
    ranges = {"B": (0, 255), "H": (0, 65535), "h": (-32768, 32767), "b": (-128, 127)}
    ranges["I"] = (0, 2**32 - 1)
    values: dict[str, int | str] = {}
    for f, code in zip(fields(ArcosConfig), FIELD_CODES, strict=True):
        values[f.name] = draw(text) if code == "s" else draw(st.integers(*ranges[code]))
    return ArcosConfig(**values)  # type: ignore[arg-type]


@given(configs())
def test_every_config_round_trips(config: ArcosConfig) -> None:
    assert decode_config(parse_one(encode_config(config))) == config


def test_a_config_cut_after_the_firmware_version_keeps_defaults_past_it() -> None:
    full = ArcosConfig(
        robot_type="Pioneer", subtype="p3dx", serial_number="SIM", trans_vel_top=1200,
        firmware_version="x", gyro_cw=7, high_temp_shutdown=40,
    )  # fmt: skip
    cut = decode_config(parse_one(encode_config(full, n_fields=48)))
    assert cut == replace(full, gyro_cw=0, high_temp_shutdown=-128)
    assert cut.is_sim and cut.trans_vel_top == 1200


# --- the wrap rules (§7.1) ---


def test_unwrap_delta_takes_big_jumps_for_wraps() -> None:
    assert unwrap_delta(10, 32760) == 18
    assert unwrap_delta(32760, 10) == -18
    assert unwrap_delta(4000, 0) == 4000  # under the threshold: a real move


def server_sip(pose: Pose, params: ArcosParams) -> Sip:
    return Sip(
        x=params.dist_units(pose.x), y=params.dist_units(pose.y), th=params.angle_units(pose.theta)
    )


@pytest.mark.parametrize("params", [P3DX_PARAMS, P3DX_SH_PARAMS])
@given(
    start=st.tuples(st.floats(-30, 30), st.floats(-30, 30), st.floats(-3.1, 3.1)),
    steps=st.lists(
        st.tuples(st.floats(-0.25, 0.25), st.floats(-0.25, 0.25), st.floats(-0.6, 0.6)),
        min_size=1,
        max_size=80,
    ),
)
def test_odometry_follows_any_path_across_position_and_heading_wraps(
    params: ArcosParams, start: tuple[float, float, float], steps: list
) -> None:
    """The server encodes absolute poses (wrapping x/y at 15 bits, θ at ±π); the tracker's
    pose relative to the first SIP equals the true motion up to one unit of quantization."""
    tracker = OdometryTracker(params)
    true = Pose(*start)
    first = true
    tracker.update(*_xyz(server_sip(true, params)))
    for dx, dy, dth in steps:
        true = Pose(true.x + dx, true.y + dy, true.theta + dth)
        pose = tracker.update(*_xyz(server_sip(true, params)))
    expected = true.relative_to(first)
    # one unit per axis, plus the first heading's half-unit rounding turning the whole path
    tol = 1.5 * params.dist_conv_mm / 1000.0
    tol += 0.5 * params.angle_conv_rad * math.hypot(expected.x, expected.y)
    assert math.hypot(pose.x - expected.x, pose.y - expected.y) <= tol + 1e-9
    assert abs(angle_diff(pose.theta, expected.theta)) <= 1.5 * params.angle_conv_rad


def _xyz(sip: Sip) -> tuple[int, int, int]:
    return sip.x, sip.y, sip.th


def test_the_first_sip_is_only_a_reference_and_reconnects_continue_the_pose() -> None:
    tracker = OdometryTracker(P3DX_PARAMS)
    assert tracker.update(5000, 7000, 1000) == Pose()
    tracker.update(5000 + round(100 / 0.485), 7000, 1000)  # 100 mm along the raw x axis
    moved = tracker.pose
    tracker.rebase()
    assert tracker.update(123, 456, -789) == moved  # a new session's first SIP: no jump


def test_a_real_robot_is_decoded_at_4096_units_per_turn_a_simulator_with_arias_factor() -> None:
    assert params_for("p3dx", "Pioneer3").angle_conv_rad == FIRMWARE_ANGLE_CONV
    assert params_for("p3dx", "MobileSim").angle_conv_rad == pytest.approx(0.00153)
    assert params_for("P3DX-SH").dist_conv_mm == 1.0
    with pytest.raises(RobotLinkError, match="unknown robot subtype 'p3at'"):
        params_for("p3at")
