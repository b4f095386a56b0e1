"""How the live runtime runs: loop rate, watchdog, link timeout, telemetry, run logs."""

from __future__ import annotations

import math
from dataclasses import dataclass

from core.errors import InvalidParameter
from server.runlog import DEFAULT_KEEP_RUNS
from server.runtime.planning import PlanningMode


@dataclass(frozen=True)
class RuntimeOptions:
    """How the loop runs.

    Args:
        loop_hz: ticks per second of robot time (the simulated robot reports this often).
        stall_s: wall seconds without a tick after which the watchdog stops the robot.
        link_timeout_s: wall seconds without a robot report before the link counts as lost.
        telemetry_every: publish telemetry every this many ticks.
        planning: ``process`` (a worker process, the default) or ``thread``.
        runs_keep: run logs kept; older ones are deleted as new missions start.
        cloud_every: a tick message carries the particle cloud every this many ticks (the
            cloud is the heaviest part of a message; a second's worth of ticks at 10 Hz).
        cloud_max: particles in that cloud (decimated from the localizer's).
    """

    loop_hz: float = 10.0
    stall_s: float = 1.0
    link_timeout_s: float = 2.0
    telemetry_every: int = 1
    planning: PlanningMode = "process"
    runs_keep: int = DEFAULT_KEEP_RUNS
    cloud_every: int = 10
    cloud_max: int = 100

    def __post_init__(self) -> None:
        for name in ("loop_hz", "stall_s", "link_timeout_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InvalidParameter(
                    f"{name} must be a positive number of seconds or Hz; got {value}"
                )
        for name in ("telemetry_every", "runs_keep", "cloud_every"):
            if getattr(self, name) < 1:
                raise InvalidParameter(f"{name} must be at least 1; got {getattr(self, name)}")
        if self.cloud_max < 0:
            raise InvalidParameter(f"cloud_max must be 0 (no cloud) or more; got {self.cloud_max}")
        if self.planning not in ("process", "thread"):
            raise InvalidParameter(f"planning must be 'process' or 'thread'; got {self.planning!r}")
