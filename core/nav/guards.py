"""Small safety rules of the navigator that do not fit the collision monitor's sonar model.

* Reversing without sonars behind the axle (the thesis' front ring) is checked against what
  the navigator knows: the map and the echoes it has marked.
* The impedance method reacts to the echoes the map does not explain (an option).
* An XY PID asked to back toward a target behind it turns to face it instead.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from core.geometry import Pose, wrap_angle
from core.maps.grid import OccupancyGrid
from core.messages import DriveCommand
from core.robot import integrate_arc

#: Reaction time of the drive (one cycle of latency plus the wheel lag) for stopping distances.
REACTION_S = 0.35


def stopping_distance_m(v_mps: float, accel_mps2: float) -> float:
    """How far a robot at ``v_mps`` runs before it stands still, braking at ``accel_mps2``."""
    v = max(0.0, v_mps)
    return v * REACTION_S + v * v / (2.0 * accel_mps2)


def reverse_blocked(
    grid: OccupancyGrid, pose: Pose, cmd: DriveCommand, reach_m: float, radius_m: float
) -> bool:
    """Whether backing along the arc of ``cmd`` (v < 0) for ``reach_m`` meets ``grid`` with a
    disc of ``radius_m``."""
    if cmd.v_mps >= 0:
        return False
    kappa = cmd.omega_radps / cmd.v_mps
    step = 0.05
    for k in range(1, math.ceil(reach_m / step) + 1):
        p = integrate_arc(pose, -1.0, -kappa, k * step)
        if grid.collides_circle(p.x, p.y, radius_m):
            return True
    return False


def unexplained(
    ranges_m: Sequence[float], expected_m: NDArray[np.float64], tol_m: float
) -> tuple[float, ...]:
    """The ranges with every echo the map explains (no nearer than predicted less ``tol_m``)
    set to ``inf``."""
    return tuple(
        math.inf if k < len(expected_m) and r >= expected_m[k] - tol_m else r
        for k, r in enumerate(ranges_m)
    )


def face_first(velocity: tuple[float, float], theta_rad: float) -> DriveCommand:
    """Turn on the spot toward a commanded world velocity (1.5 rad/s per rad, at most 1)."""
    turn = wrap_angle(math.atan2(velocity[1], velocity[0]) - theta_rad)
    return DriveCommand(0.0, max(-1.0, min(1.0, 1.5 * turn)))
