"""The sim-server against a scripted client that replays what ARIA sends, byte for byte
(arcos-protocol.md §3.1, §3.4, §4; the literal bytes are the doc's or computed by hand)."""

import asyncio
import math
import time

from core.geometry import Pose
from server.arcos.config import decode_config
from server.arcos.framing import Packet, StreamParser
from server.arcos.packets import SimPose
from server.arcos.params import P3DX_PARAMS
from server.arcos.sip import decode_sip, is_sip
from tests.server.arcos.conftest import Served

H = bytes.fromhex
SYNC0, SYNC1, SYNC2 = H("FAFB03000000"), H("FAFB03010001"), H("FAFB03020002")
PULSE = SYNC0
OPEN_1 = H("FAFB06013B0100023B")
CLOSE_1 = H("FAFB06023B0100033B")
CONFIG_1 = H("FAFB06123B0100133B")
BATTERYINFO_1 = H("FAFB063E3B01003F3B")
SETV_2200 = H("FAFB06063B98089E43")
SETRV_500 = H("FAFB060A3BF401FE3C")
ENABLE_1 = H("FAFB06043B0100053B")
ENABLE_0 = H("FAFB06043B0000043B")
SOUNDTOG_0 = H("FAFB065C3B00005C3B")
LASER_POWER = H("FAFB061F3B010B2046")  # 31 with bytes (11, 1)
LASER_SETUP = H("FAFB06241B5A007E1B FAFB06253B5A007F3B FAFB06263B64008A3B FAFB06233B0200253B")
VEL_200 = H("FAFB060B3BC800D33B")
RVEL_M10 = H("FAFB06151B0A001F1B")
MOBILESIM_SYNC2 = H("FAFB1A02 4D6F62696C6553696D00 50696F6E65657200 7033647800 9345")


class Aria:
    """A raw client: writes exact bytes, reads packets."""

    def __init__(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        self.reader, self.writer, self.parser = reader, writer, StreamParser()
        self.queue: list[Packet] = []

    @classmethod
    async def connect(cls, port: int) -> "Aria":
        return cls(*await asyncio.open_connection("127.0.0.1", port))

    def send(self, data: bytes) -> None:
        self.writer.write(data)

    async def packet(self, timeout_s: float = 1.0) -> Packet | None:
        end = time.monotonic() + timeout_s
        while not self.queue:
            try:
                data = await asyncio.wait_for(self.reader.read(4096), end - time.monotonic())
            except TimeoutError:
                return None
            self.queue += self.parser.feed(data)
        return self.queue.pop(0)

    async def raw_reply(self, timeout_s: float = 1.0) -> bytes:
        p = await self.packet(timeout_s)
        assert p is not None, "no reply"
        return p.encode()

    async def until(self, pid: int, timeout_s: float = 1.5) -> Packet:
        end = time.monotonic() + timeout_s
        while (p := await self.packet(end - time.monotonic())) is not None:
            if p.id == pid:
                return p
        raise AssertionError(f"no packet 0x{pid:02X} within {timeout_s} s")

    async def sips_for(self, seconds: float) -> list[Packet]:
        end, got = time.monotonic() + seconds, []
        while (p := await self.packet(end - time.monotonic())) is not None:
            if is_sip(p.id):
                got.append(p)
        return got

    async def close(self) -> None:
        self.writer.close()
        await self.writer.wait_closed()


async def test_arias_connect_and_drive_sequence_byte_for_byte(sim: Served) -> None:
    aria = await Aria.connect(sim.port)
    for sync, echo in ((SYNC0, SYNC0), (SYNC1, SYNC1)):
        for _ in range(3):  # tests/testMobileSim.cpp sends each SYNC three times
            aria.send(sync)
            assert await aria.raw_reply() == echo
    aria.send(SYNC2)
    assert await aria.raw_reply() == MOBILESIM_SYNC2
    assert await aria.packet(0.25) is None  # no SIPs before OPEN
    await asyncio.sleep(0.1)
    aria.send(OPEN_1)
    assert is_sip((await aria.until(0x32)).id)
    aria.send(CONFIG_1)
    config = decode_config(await aria.until(0x20))
    assert config.is_sim and config.name == "MobileSim" and config.subtype == "p3dx"
    assert config.trans_vel_top >= 1000 and config.rot_vel_top >= 100  # zeros would freeze ARIA
    assert config.trans_vel_max and config.trans_accel and config.sip_cycle_ms == 100
    for data in (BATTERYINFO_1, SETV_2200, SETRV_500, ENABLE_1, SOUNDTOG_0, LASER_POWER):
        aria.send(data)
    aria.send(LASER_SETUP)  # 35-38 are sim-laser set-up here, not gripper commands: ignored
    first = decode_sip(await aria.until(0x32))
    assert first.flags & 1  # motors enabled
    aria.send(VEL_200)
    sips = await aria.sips_for(0.55)
    aria.send(VEL_200)  # ARIA's 500 ms refresh
    sips += await aria.sips_for(0.5)
    moved = decode_sip(sips[-1])
    assert 9 <= len(sips) <= 12  # one SIP per 100 ms
    dx_mm = ((moved.x - first.x) & 0x7FFF) * P3DX_PARAMS.dist_conv_mm
    assert 50 < dx_mm < 150  # 0.2 m/s for ~1 s, after latency, the 0.3 m/s² ramp and lag
    assert moved.left_vel == moved.right_vel and 150 < moved.left_vel <= 200
    assert sips[-1].id == 0x33  # moving
    aria.send(RVEL_M10)
    turned = decode_sip((await aria.sips_for(0.5))[-1])
    assert turned.th < moved.th and turned.rot_vel_x10 is not None and turned.rot_vel_x10 < 0
    aria.send(PULSE)
    aria.send(ENABLE_0)
    await asyncio.sleep(0.1)
    aria.send(CLOSE_1)
    await aria.sips_for(0.15)
    assert await aria.sips_for(0.35) == []  # CLOSE stopped the stream
    await aria.close()
    # the next client is served, and finds the robot where the last one left it
    assert sim.server.firmware.motors_enabled is False
    again = await Aria.connect(sim.port)
    again.send(SYNC0)
    assert await again.raw_reply() == SYNC0
    await again.close()


async def test_commands_before_open_are_ignored_and_sync_replies_follow_state(sim: Served) -> None:
    aria = await Aria.connect(sim.port)
    aria.send(ENABLE_1 + VEL_200)  # not open yet: ignored
    aria.send(OPEN_1)  # OPEN without the SYNCs is still OPEN (command 1 with an argument)
    await aria.until(0x32)
    aria.send(SYNC0)  # after OPEN, command 0 is PULSE: no echo, SIPs go on
    got = [p.id for p in [await aria.packet() for _ in range(3)] if p is not None]
    assert got and all(is_sip(i) for i in got)
    assert not sim.server.firmware.motors_enabled
    await aria.close()


async def test_sim_set_pose_moves_the_truth_not_the_odometry_and_sim_reset_restores(
    sim: Served,
) -> None:
    aria = await Aria.connect(sim.port)
    aria.send(OPEN_1)
    before = decode_sip(await aria.until(0x32))
    aria.send(SimPose(3000, 4500, 90).encode())
    await aria.sips_for(0.25)
    fw = sim.server.firmware
    assert fw.body.true_pose.x == 3.0 and fw.body.true_pose.y == 4.5
    assert math.isclose(fw.body.true_pose.theta, math.pi / 2)
    after = decode_sip((await aria.sips_for(0.15))[-1])
    assert (after.x, after.y, after.th) == (before.x, before.y, before.th)
    # near a wall the sonars see it: sonar 3/4 (front, ±10°) face the wall at y = 20 m
    aria.send(SimPose(10000, 18500, 90).encode())
    ranges: dict[int, int] = {}
    for p in await aria.sips_for(0.35):
        ranges.update(decode_sip(p).sonars)
    # the wall's inner face is at 19.95 m; the transducer 0.166 m ahead of the centre
    assert abs(ranges[3] / 1000 - (19.95 - 18.5 - 0.166 / math.cos(math.radians(10)))) < 0.06
    aria.send(H("FAFB03E100E1"))  # SIM_RESET
    await aria.sips_for(0.25)
    assert fw.body.true_pose == Pose(10.0, 10.0, 0.0) and fw.odom_pose == Pose()
    await aria.close()


async def test_the_watchdog_stops_a_robot_whose_client_fell_silent() -> None:
    from tests.server.arcos.conftest import serve

    served, tcp = await serve(speed=4.0, watchdog_s=0.3)
    try:
        aria = await Aria.connect(served.port)
        aria.send(OPEN_1 + ENABLE_1 + VEL_200)
        sips = await aria.sips_for(1.0)  # no keep-alive: stop after 0.3 s (real time)
        last = decode_sip(sips[-1])
        assert abs(last.left_vel) <= 2 and abs(last.right_vel) <= 2
        assert max(decode_sip(p).left_vel for p in sips) > 20
        await aria.close()
    finally:
        tcp.close()
        await served.server.close()
