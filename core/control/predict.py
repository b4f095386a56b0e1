"""A nominal model of the P3-DX drive, run inside a controller to predict where the robot goes.

It mirrors what the firmware and motors do to a command (digest §4-§5, :mod:`core.sim.plant`):
one cycle of latency, the (v, ω) set-point ramped at the robot's acceleration limits, and
the wheels following it through a first-order lag. It holds only the controller's own
knowledge: the commands it sent, the robot's nominal limits, a lag time constant (the
thesis identified 0.23-0.26 s) and the robot's reports, which pull its wheel speeds back to
the measured ones, so a heavier robot or a slower motor shows up as a prediction error the
feedback then corrects, not as a hidden perfect model.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from core.geometry import Pose
from core.robot import RobotModel, body_to_wheels, integrate_arc_xyt, wheels_to_body

#: The P3-DX wheels' lag time constant (s) that the drive models assume: the thesis
#: identified 0.23-0.26 s (digest §5).
NOMINAL_LAG_S = 0.25


def _toward(current: float, target: float, step: float) -> float:
    delta = target - current
    return target if abs(delta) <= step else current + math.copysign(step, delta)


@dataclass
class DriveState:
    """Set-point and wheel speeds of the nominal drive (m/s, rad/s)."""

    v_set: float = 0.0
    w_set: float = 0.0
    left: float = 0.0
    right: float = 0.0


class DrivePredictor:
    """The controller's model of latency, ramps and wheel lag.

    Args:
        model: nominal limits and track.
        cycle_s: command cycle.
        lag_s: wheel lag time constant.
        latency_cycles: cycles between sending and the firmware using a command.
        substeps: integration steps per cycle.
    """

    def __init__(
        self,
        model: RobotModel,
        cycle_s: float,
        lag_s: float,
        latency_cycles: int = 1,
        substeps: int = 5,
    ) -> None:
        self.model, self.dt, self.lag_s = model, cycle_s, lag_s
        self.latency, self.substeps = latency_cycles, substeps
        h = cycle_s / substeps
        self._lag_gain = 1.0 - math.exp(-h / lag_s) if lag_s > 0 else 1.0  # per substep
        self.reset()

    def reset(self) -> None:
        """At rest, nothing pending."""
        self.state = DriveState()
        self.pending: deque[tuple[float, float]] = deque([(0.0, 0.0)] * self.latency)
        self._last_avg = (0.0, 0.0)

    def _cycle(
        self, state: DriveState, target: tuple[float, float], pose: Pose | None
    ) -> tuple[DriveState, Pose | None, tuple[float, float]]:
        """One cycle from ``state`` toward ``target``; returns the new state, pose, mean wheels."""
        m, h, a = self.model, self.dt / self.substeps, self._lag_gain
        v_step, w_step, track = m.accel_mps2 * h, m.rot_accel_radps2 * h, m.track_m
        v_set, w_set, left, right = state.v_set, state.w_set, state.left, state.right
        x, y, theta = (pose.x, pose.y, pose.theta) if pose is not None else (0.0, 0.0, 0.0)
        sum_l = sum_r = 0.0
        for _ in range(self.substeps):
            v_set = _toward(v_set, target[0], v_step)
            w_set = _toward(w_set, target[1], w_step)
            left_set, right_set = body_to_wheels(v_set, w_set, track)
            left += (left_set - left) * a
            right += (right_set - right) * a
            if pose is not None:
                x, y, theta = integrate_arc_xyt(x, y, theta, *wheels_to_body(left, right, track), h)
            sum_l += left
            sum_r += right
        moved = Pose(x, y, theta) if pose is not None else None
        mean = (sum_l / self.substeps, sum_r / self.substeps)
        return DriveState(v_set, w_set, left, right), moved, mean

    def observe(self, left_mps: float, right_mps: float) -> None:
        """Correct the wheel speeds by the gap between measured and predicted cycle means."""
        self.state.left += left_mps - self._last_avg[0]
        self.state.right += right_mps - self._last_avg[1]

    def send(self, v_mps: float, omega_radps: float) -> None:
        """Record the command sent now and advance the model one cycle."""
        self.pending.append((v_mps, omega_radps))
        target = self.pending.popleft()
        self.state, _, self._last_avg = self._cycle(self.state, target, None)

    def predict(self, pose: Pose, future: list[tuple[float, float]]) -> tuple[Pose, DriveState]:
        """Pose and drive state after the pending commands and then ``future`` are sent.

        The horizon is ``len(future)`` cycles; ``future[0]`` is the command about to be sent.
        """
        poses, state = self._run(pose, future)
        return (poses[-1] if poses else pose), state

    def trace(self, pose: Pose, future: list[tuple[float, float]]) -> list[Pose]:
        """The pose at the end of each cycle of :meth:`predict`'s horizon."""
        return self._run(pose, future)[0]

    def _run(self, pose: Pose, future: list[tuple[float, float]]) -> tuple[list[Pose], DriveState]:
        state, poses = self.state, []
        queue = list(self.pending) + future
        for target in queue[: len(future)]:
            state, moved, _ = self._cycle(state, target, pose)
            assert moved is not None
            pose = moved
            poses.append(pose)
        return poses, state

    def start_moving(self, v_mps: float, omega_radps: float, sent: tuple[float, float]) -> None:
        """Start from a robot measured at (v, ω), set-point and wheels alike, with ``sent``
        the command in flight (the state of a predictor that did not see the commands)."""
        left, right = body_to_wheels(v_mps, omega_radps, self.model.track_m)
        self.state = DriveState(v_mps, omega_radps, left, right)
        self.pending = deque([sent] * self.latency)
        self._last_avg = (left, right)
