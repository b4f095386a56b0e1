"""ArcosClient ↔ sim-server over loopback: connect, drive, odometry against the truth."""

import asyncio
import math

import pytest

from core.errors import RobotLinkError
from core.geometry import angle_diff
from server.arcos.client import ArcosClient, ClientOptions
from server.arcos.commands import Cmd
from server.robots import ArcosRobot, drive_distance, turn_by
from tests.server.arcos.conftest import Served
from tests.server.arcos.proxy import Proxy


async def test_connect_sends_what_aria_sends_in_order(sim: Served) -> None:
    proxy = await Proxy(sim.port).start()
    client = ArcosClient(proxy.url)
    ident = await client.connect()
    assert (ident.name, ident.type, ident.subtype) == ("MobileSim", "Pioneer", "p3dx")
    assert client.config is not None and client.config.is_sim
    await client.close()
    await asyncio.sleep(0.05)
    sent = [(c.number, c.arg) for _, c in proxy.sent]
    c = client.config
    expected_start = [
        (0, None), (1, None), (2, None), (1, 1), (18, 1), (62, 1),
        (6, c.trans_vel_max), (5, c.trans_accel), (5, -c.trans_decel),
        (10, c.rot_vel_max), (23, c.rot_accel), (23, -c.rot_decel),
    ]  # fmt: skip
    assert sent[: len(expected_start)] == expected_start
    assert sent[-2:] == [(4, 0), (2, 1)]  # disconnect: ENABLE 0, CLOSE 1
    await proxy.close()


async def test_a_square_driven_by_odometry_matches_the_simulators_truth(fast_sim: Served) -> None:
    robot = ArcosRobot(fast_sim.url)
    await robot.connect()
    body = fast_sim.server.firmware.body
    start = body.true_pose
    corners = []
    for _ in range(4):
        await drive_distance(robot, 0.6, 0.4)
        await turn_by(robot, math.pi / 2, math.radians(60))
        corners.append(((await robot.next_observation()).pose, body.true_pose.relative_to(start)))
    for odom, truth in corners:  # the client's ARIA-style pose is the simulator's motion
        assert math.hypot(odom.x - truth.x, odom.y - truth.y) < 0.003
        assert abs(angle_diff(odom.theta, truth.theta)) < math.radians(0.2)
    assert math.hypot(corners[0][1].x - 0.6, corners[0][1].y) < 0.01
    assert math.hypot(corners[1][1].x - 0.6, corners[1][1].y - 0.6) < 0.03
    assert math.hypot(corners[3][1].x, corners[3][1].y) < 0.05  # the square closes
    state = robot.client.state
    assert state is not None and len(state.sonars) == 16 and state.battery_v == pytest.approx(13.0)
    assert robot.state is not None and len(robot.state.sonar_ranges_m) == 16
    await robot.close()


async def test_vel2_sets_each_wheel_and_the_estop_brakes_harder_than_stop(fast_sim: Served) -> None:
    client = ArcosClient(fast_sim.url, ClientOptions(command_mode="vel2"))
    await client.connect()
    await client.enable_motors()
    await client.drive(0.3, 0.0)  # in vel2 mode drive() goes out as VEL2
    for _ in range(30):
        s = await client.next_state()
    assert s.left_mps == pytest.approx(0.3, abs=0.005) and s.right_mps == pytest.approx(
        0.3, abs=0.005
    )
    await client.set_wheels(0.2, 0.4)
    for _ in range(30):
        s = await client.next_state()
    assert (s.left_mps, s.right_mps) == (
        pytest.approx(0.2, abs=0.005),
        pytest.approx(0.4, abs=0.005),
    )
    assert s.omega_radps == pytest.approx(0.2 / client.params.track_m, rel=0.03)

    async def braking_distance(brake: str) -> float:
        await client.drive(0.5, 0.0)
        for _ in range(30):
            s = await client.next_state()
        x0 = s.pose
        await (client.estop() if brake == "estop" else client.stop())
        for _ in range(30):
            s = await client.next_state()
        assert abs(s.v_mps) < 0.002
        return math.hypot(s.pose.x - x0.x, s.pose.y - x0.y)

    gentle, hard = await braking_distance("stop"), await braking_distance("estop")
    assert hard < 0.7 * gentle
    await client.close()


async def test_move_is_done_by_the_firmware(fast_sim: Served) -> None:
    client = ArcosClient(fast_sim.url)
    await client.connect()
    await client.enable_motors()
    x0 = (await client.next_state()).pose.x
    await client.move(0.5)
    for _ in range(80):
        s = await client.next_state()
    assert s.pose.x - x0 == pytest.approx(0.5, abs=0.003) and abs(s.v_mps) < 0.002
    await client.close()


async def test_commands_on_a_closed_client_fail_clearly(sim: Served) -> None:
    client = ArcosClient(sim.url)
    with pytest.raises(RobotLinkError, match="cannot drive: the robot link is idle"):
        await client.drive(0.1, 0.0)
    await client.connect()
    await client.close()
    with pytest.raises(RobotLinkError, match="closed"):
        await client.send(Cmd.PULSE)
    with pytest.raises(RobotLinkError, match="was closed"):
        await client.connect()


async def test_nothing_listening_is_a_clear_error() -> None:
    client = ArcosClient("tcp://127.0.0.1:1")
    with pytest.raises(RobotLinkError, match="cannot connect to tcp://127.0.0.1:1"):
        await client.connect()


def test_bad_robot_urls_say_what_is_expected() -> None:
    with pytest.raises(RobotLinkError, match="use tcp://HOST:PORT"):
        ArcosClient("udp://robot")
    assert str(ArcosClient("tcp://10.0.0.2").url) == "tcp://10.0.0.2:8101"
    assert ArcosClient("serial:///dev/ttyUSB0?baud=38400").url.baud == 38400


async def test_the_first_sip_is_the_origin_whatever_the_servers_odometry(
    fast_sim: Served,
) -> None:
    fw = fast_sim.server.firmware
    fw.enable(True)
    fw.set_vel(0.3)
    await asyncio.sleep(0.1)
    fw.stop()
    client = ArcosClient(fast_sim.url)
    await client.connect()
    s = await client.next_state()
    assert math.hypot(s.pose.x, s.pose.y) < 0.08  # only the motion since connecting
    assert s.encoder_pose.x > 0.1  # the server's own odometry is kept too
    await client.close()
