"""A long drive among unmapped boxes: the filter stays right and never calls itself lost.

Before the main mode was the heaviest cluster and a ``localized`` filter stopped injecting
random particles, shifts beside unmapped pallets reported ``lost`` while the estimate was
0.05 m right (a few injected particles pulled the mean, or grew into a look-alike mode).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from core.localization import MonteCarloLocalizer
from core.messages import DriveCommand
from core.robot import P3DX
from core.sim.robot import SimulatedRobot
from core.sim.sonar import SonarOptions
from tests.core.localization.driving import (
    NOISY_PLANT,
    WAREHOUSE_LOOP,
    WAREHOUSE_START,
    drive,
    load,
    warehouse_with_boxes,
)

#: Within this of the truth a ``lost`` verdict is spurious (twice the station tolerance).
RIGHT_M = 0.3
#: Every particle of the default cloud.
P3DX_PARTICLES = 500


def test_five_minutes_among_unmapped_boxes_never_lost_while_right() -> None:
    grid, world = warehouse_with_boxes()
    mcl = MonteCarloLocalizer(grid, P3DX, WAREHOUSE_START, seed=1)
    trace = drive(world, WAREHOUSE_START, WAREHOUSE_LOOP, mcl, 3000, seed=3)  # 300 s, 2 loops
    assert trace.collisions == 0
    odometry_m = sum(
        a.distance_to(b) for a, b in zip(trace.odometry, trace.odometry[1:], strict=False)
    )
    assert odometry_m >= 120.0  # nearly two laps of the 70 m loop
    errors = np.array(trace.errors_m())
    status = np.array([e.status for e in trace.estimates])
    spurious = np.nonzero((status == "lost") & (errors <= RIGHT_M))[0]
    assert spurious.tolist() == []
    assert np.count_nonzero(status == "lost") == 0
    assert float(np.percentile(errors, 95)) <= 0.12
    assert float(errors.max()) <= RIGHT_M


def test_a_crowd_around_a_localized_robot_does_not_move_it_to_a_look_alike_aisle() -> None:
    """Echoes short of every mapped surface (people all around for 3 s) lower the average
    weight. Before, random particles and a mean they pulled carried this robot 3.1 m north to
    the next aisle, which looks the same; now its estimate stays with it, and while it is
    ``localized`` its cloud holds together."""
    grid, world = load("warehouse", with_world=False)
    robot = SimulatedRobot(
        world, WAREHOUSE_START, P3DX, NOISY_PLANT, SonarOptions(poses=P3DX.sonar_poses), seed=2
    )
    mcl = MonteCarloLocalizer(grid, P3DX, WAREHOUSE_START, seed=2)
    rng = np.random.default_rng(0)
    spans_m = []  # while localized in and after the crowd: the farthest particle (m)
    for step in range(200):  # 20 s east along the south aisle at 0.3 m/s
        obs = robot.step(DriveCommand(0.3, 0.0))
        if 100 <= step < 130:  # for 3 s every sonar sees someone 0.4–0.9 m away
            crowd = tuple(float(r) for r in rng.uniform(0.4, 0.9, len(obs.sonar_ranges_m)))
            obs = replace(obs, sonar_ranges_m=crowd)
        mcl.locate(obs)
        if step >= 100 and mcl.estimate.status == "localized":
            cloud, est = mcl.particles(P3DX_PARTICLES), mcl.estimate.pose
            spans_m.append(float(np.hypot(cloud[:, 0] - est.x, cloud[:, 1] - est.y).max()))
    assert len(spans_m) >= 10  # it stayed localized for a while among the crowd
    assert max(spans_m) <= 1.0
    assert mcl.estimate.pose.distance_to(robot.true_pose) <= 0.15
