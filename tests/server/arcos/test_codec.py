"""Framing, arguments and the command table against arcos-protocol.md's worked examples, and
round trips of every packet type (hypothesis)."""

import pytest
from hypothesis import given
from hypothesis import strategies as st

from server.arcos.commands import (
    Cmd,
    Command,
    decode_command,
    encode_command,
    encode_data_command,
    encode_str_command,
    encode_two_bytes,
    encode_vel2,
)
from server.arcos.framing import Packet, StreamParser, checksum, frame
from server.arcos.packets import MOBILESIM_P3DX, EncoderCounts, Identity, IoState, SimPose


def h(text: str) -> bytes:
    return bytes.fromhex(text)


def parse_one(data: bytes) -> Packet:
    (packet,) = StreamParser().feed(data)
    return packet


# the doc's §2.3 table (computed there and checked against ARIA's packet log)
WORKED = [
    (encode_command(Cmd.SYNC0), "FA FB 03 00 00 00"),
    (encode_command(Cmd.SYNC1), "FA FB 03 01 00 01"),
    (encode_command(Cmd.SYNC2), "FA FB 03 02 00 02"),
    (encode_command(Cmd.OPEN, 1), "FA FB 06 01 3B 01 00 02 3B"),
    (encode_command(Cmd.CLOSE, 1), "FA FB 06 02 3B 01 00 03 3B"),
    (encode_command(Cmd.ENABLE, 1), "FA FB 06 04 3B 01 00 05 3B"),
    (encode_command(Cmd.VEL, 200), "FA FB 06 0B 3B C8 00 D3 3B"),
    (encode_command(Cmd.VEL, -200), "FA FB 06 0B 1B C8 00 D3 1B"),
    (encode_command(Cmd.RVEL, -10), "FA FB 06 15 1B 0A 00 1F 1B"),
    (encode_str_command(Cmd.SIM_MESSAGE, "hi"), "FA FB 08 EE 2B 02 68 69 00 59 93"),
    (
        MOBILESIM_P3DX.encode(),
        "FA FB 1A 02 4D 6F 62 69 6C 65 53 69 6D 00 50 69 6F 6E 65 65 72 00 70 33 64 78 00 93 45",
    ),
    (SimPose(1000, -2000, 90).encode(), "FA FB 10 E0 00 E8 03 00 00 30 F8 FF FF 5A 00 00 00 52 FA"),
    (encode_vel2(-10, 5), "FA FB 06 20 1B FB 09 1B 24"),  # the VEL2 trap, §5.2
]


@pytest.mark.parametrize(("encoded", "wire"), WORKED)
def test_worked_examples_byte_for_byte(encoded: bytes, wire: str) -> None:
    assert encoded == h(wire)
    assert parse_one(encoded).encode() == encoded


def test_checksum_adds_big_endian_words_and_xors_an_odd_byte() -> None:
    assert checksum(b"\x0b\x3b\xc8\x00") == 0xD33B
    assert checksum(b"\x00") == 0x0000
    assert checksum(b"\xee\x2b\x02\x68\x69\x00\x00") == 0x5993  # 7 bytes: last is XORed
    assert checksum(b"\x01\x02\x03") == (0x0102 ^ 0x03)
    assert checksum(b"\xff\xff\xff\xff\x00\x02") == 0x0000  # wraps at 16 bits


def test_frame_rejects_an_empty_or_oversized_body() -> None:
    with pytest.raises(ValueError, match="1..253"):
        frame(b"")
    with pytest.raises(ValueError, match="1..253"):
        frame(bytes(254))


def test_negative_ints_are_sign_and_magnitude_not_twos_complement() -> None:
    assert decode_command(parse_one(encode_command(Cmd.HEAD, -90))).arg == -90
    assert encode_command(Cmd.HEAD, -90)[4:7] == h("1B 5A 00")
    with pytest.raises(ValueError, match="outside"):
        encode_command(Cmd.VEL, 40000)


@given(st.integers(0, 255), st.integers(-32768, 32767))
def test_int_commands_round_trip(number: int, value: int) -> None:
    cmd = decode_command(parse_one(encode_command(number, value)))
    assert cmd == Command(number, value)


@given(st.integers(0, 255))
def test_no_argument_commands_round_trip(number: int) -> None:
    assert decode_command(parse_one(encode_command(number))) == Command(number)


@given(st.integers(-127, 127), st.integers(-127, 127))
def test_vel2_wheels_round_trip_even_when_the_left_wheel_makes_it_negative(
    left: int, right: int
) -> None:
    cmd = decode_command(parse_one(encode_vel2(left, right)))
    assert cmd.vel2_units() == (left, right)
    assert (cmd.int_arg or 0) < 0 if left < 0 else (cmd.int_arg or 0) >= 0


def test_vel2_clips_to_a_signed_byte_instead_of_overflowing_as_aria_does() -> None:
    assert decode_command(parse_one(encode_vel2(200, -300))).vel2_units() == (127, -127)


@given(st.integers(0, 255), st.integers(0, 255))
def test_two_byte_arguments_round_trip(high: int, low: int) -> None:
    assert decode_command(parse_one(encode_two_bytes(Cmd.DIGOUT, high, low))).two_bytes() == (
        high,
        low,
    )


def test_laser_power_legacy_two_bytes_as_aria_sends_them() -> None:
    assert encode_two_bytes(31, 11, 1) == h("FA FB 06 1F 3B 01 0B 20 46")


@given(st.text(st.characters(min_codepoint=1, max_codepoint=255), max_size=199))
def test_string_commands_round_trip(text: str) -> None:
    assert decode_command(parse_one(encode_str_command(Cmd.SIM_MESSAGE, text))).text() == text


@given(st.binary(max_size=200))
def test_raw_data_commands_keep_their_bytes(data: bytes) -> None:
    assert decode_command(parse_one(encode_data_command(Cmd.SIM_CTRL, data))).arg == data


def test_odd_arguments_are_flagged_not_raised() -> None:
    assert decode_command(Packet(11, b"\x3b\x01")).malformed
    assert decode_command(Packet(11, b"\x77\x01\x00")).malformed


def test_command_numbers_match_the_doc_table() -> None:
    expected = {
        "PULSE": 0, "OPEN": 1, "CLOSE": 2, "ENABLE": 4, "SETA": 5, "SETV": 6, "MOVE": 8,
        "SETRV": 10, "VEL": 11, "HEAD": 12, "DHEAD": 13, "CONFIG": 18, "ENCODER": 19,
        "RVEL": 21, "SETRA": 23, "SONAR": 28, "STOP": 29, "VEL2": 32, "IOREQUEST": 40,
        "HOSTBAUD": 50, "ESTOP": 55, "BATTERYINFO": 62, "SOUNDTOG": 92, "SIM_SET_POSE": 224,
        "SIM_RESET": 225, "SIM_STAT": 237, "SIM_MESSAGE": 238, "SIM_EXIT": 239,
    }  # fmt: skip
    assert {name: int(Cmd[name]) for name in expected} == expected


names = st.text(st.characters(min_codepoint=1, max_codepoint=255), max_size=30)


@given(names, names, st.text("abcdefghijklmnopqrstuvwxyz0123456789-", max_size=20))
def test_identity_round_trips_with_the_subtype_lowercased(name: str, kind: str, sub: str) -> None:
    assert Identity.decode(parse_one(Identity(name, kind, sub).encode())) == Identity(
        name, kind, sub
    )
    assert Identity.decode(parse_one(Identity(name, kind, "P3DX").encode())).subtype == "p3dx"


i32 = st.integers(-(2**31), 2**31 - 1)


@given(i32, i32)
def test_encoder_packets_round_trip(left: int, right: int) -> None:
    assert EncoderCounts.decode(parse_one(EncoderCounts(left, right).encode())) == EncoderCounts(
        left, right
    )


@given(
    st.lists(st.integers(0, 255), max_size=8).map(tuple),
    st.lists(st.integers(0, 255), max_size=8).map(tuple),
    st.lists(st.integers(0, 65535), max_size=16).map(tuple),
)
def test_io_packets_round_trip(din: tuple, dout: tuple, analog: tuple) -> None:
    io = IoState(din, dout, analog)
    assert IoState.decode(parse_one(io.encode())) == io


@given(i32, i32, i32)
def test_sim_set_pose_round_trips(x: int, y: int, th: int) -> None:
    assert SimPose.decode(parse_one(SimPose(x, y, th).encode())) == SimPose(x, y, th)
    assert SimPose.decode(Packet(224, b"\0\1")) is None
