"""A long drive among unmapped boxes: the filter stays right and never calls itself lost.

Before the main mode was the heaviest cluster and a ``localized`` filter stopped injecting
random particles, shifts beside unmapped pallets reported ``lost`` while the estimate was
0.05 m right (a few injected particles pulled the mean, or grew into a look-alike mode).
"""

from __future__ import annotations

import numpy as np

from core.localization import MonteCarloLocalizer
from core.robot import P3DX
from tests.core.localization.driving import (
    WAREHOUSE_LOOP,
    WAREHOUSE_START,
    drive,
    warehouse_with_boxes,
)

#: Within this of the truth a ``lost`` verdict is spurious (twice the station tolerance).
RIGHT_M = 0.3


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
