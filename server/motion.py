"""Position-controlled motion over velocity commands: arrive at a distance or heading at rest.

The speed profile is ``min(v_max, sqrt(2·a·|e|), k·|e|)``: cruise, then brake at a rate ``a``
below the robot's deceleration limit, then close the last centimetres proportionally, which
keeps the command lag (one cycle of latency plus the wheels' lag) from overshooting.
"""

from __future__ import annotations

import math


def approach_speed(error: float, max_speed: float, decel: float, gain_per_s: float) -> float:
    """Signed speed that closes ``error`` (m or rad) and arrives at rest.

    Args:
        error: remaining distance (or angle), signed.
        max_speed: cruise speed (positive).
        decel: braking rate used for the profile (below the robot's limit).
        gain_per_s: proportional gain of the final approach.
    """
    e = abs(error)
    speed = min(max_speed, math.sqrt(2.0 * decel * e), gain_per_s * e)
    return math.copysign(speed, error)
