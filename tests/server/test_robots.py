"""The Robot interface: the in-process simulator and the ARCOS backend behave alike."""

import math
from collections.abc import AsyncIterator

import pytest

from core.errors import RobotLinkError
from server.arcos.firmware import SimFirmware
from server.arcos.sim_server import SimServer, SimServerOptions
from server.arcos.sim_world import build_simulated_robot
from server.robots import ArcosRobot, Robot, SimRobot, drive_distance, open_robot, turn_by


@pytest.fixture
async def arcos_url() -> AsyncIterator[str]:
    server = SimServer(SimFirmware(*build_simulated_robot()), SimServerOptions(speed=20.0))
    tcp = await server.serve_tcp("127.0.0.1", 0)
    yield f"tcp://127.0.0.1:{tcp.sockets[0].getsockname()[1]}"
    tcp.close()
    await server.close()


async def out_and_back(robot: Robot) -> tuple[float, float, float]:
    await robot.connect()
    forward = await drive_distance(robot, 0.2, 0.1)
    back = await drive_distance(robot, -0.2, 0.1)
    turned = await turn_by(robot, -math.pi / 2, math.radians(45))
    await robot.close()
    return forward, back, turned


async def test_both_backends_drive_out_and_back_to_the_millimetre(arcos_url: str) -> None:
    for robot in (SimRobot(speed=20.0), ArcosRobot(arcos_url)):
        forward, back, turned = await out_and_back(robot)
        assert forward == pytest.approx(0.2, abs=0.0015), type(robot).__name__
        assert back == pytest.approx(-0.2, abs=0.0015), type(robot).__name__
        assert turned == pytest.approx(-math.pi / 2, abs=math.radians(0.5))


async def test_the_simulated_robot_keeps_its_period_in_simulated_time() -> None:
    robot = SimRobot(speed=50.0)
    await robot.connect()
    await robot.drive(0.3, 0.0)
    seen = [await robot.next_observation() for _ in range(20)]
    steps = [b.t_s - a.t_s for a, b in zip(seen, seen[1:], strict=False)]
    assert all(s == pytest.approx(0.1) for s in steps)
    assert seen[-1].v_mps == pytest.approx(0.3, abs=0.01)
    assert robot.true_pose.x > 10.0  # it starts at the room's centre (10, 10)
    await robot.estop()
    await robot.close()


async def test_a_simulated_robot_must_be_connected_first() -> None:
    robot = open_robot("sim")
    assert isinstance(robot, SimRobot)
    with pytest.raises(RobotLinkError, match="call connect"):
        await robot.drive(0.1, 0.0)
    with pytest.raises(ValueError, match="speed must be a positive number"):
        SimRobot(speed=0.0)
