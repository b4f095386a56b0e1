"""Run a :class:`Reference` with a :class:`Controller` on a :class:`DiffDrivePlant`.

One implementation shared by ``carga track``, ``carga experiment`` and the tests. Sample k
holds the state at ``t_k = k·cycle``: the reference there, the robot's report (odometric
pose and measured wheel speeds over the cycle that just ended), the true pose, and the
command sent at ``t_k``. The run lasts the reference plus a settling tail, so the final
error says where the robot came to rest.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from core.control.base import Controller
from core.messages import DriveCommand, Observation
from core.robot import wheels_to_body
from core.scenarios.metrics import TrackingMetrics, tracking_metrics
from core.sim.plant import DiffDrivePlant
from core.trajectory import Reference

#: Settling time after the reference ends.
TAIL_S = 5.0

#: Column names of :meth:`TrackingRun.table`, in order (also the CSV header of ``carga track``).
COLUMNS: tuple[str, ...] = (
    "t_s",
    "ref_x_m",
    "ref_y_m",
    "ref_theta_rad",
    "ref_vx_mps",
    "ref_vy_mps",
    "odom_x_m",
    "odom_y_m",
    "odom_theta_rad",
    "true_x_m",
    "true_y_m",
    "true_theta_rad",
    "left_mps",
    "right_mps",
    "cmd_v_mps",
    "cmd_omega_radps",
    "cmd_vx_mps",
    "cmd_vy_mps",
    "error_m",
)


@dataclass(frozen=True)
class TrackingRun:
    """Arrays of one run, one row per cycle (SI units).

    Args:
        t_s: sample times, (n,).
        ref: reference x, y, θ, vx, vy, (n, 5).
        odom: odometric pose x, y, θ, (n, 3).
        true: true pose x, y, θ, (n, 3).
        wheels: measured left, right wheel speeds, (n, 2).
        cmd: commanded v (m/s), ω (rad/s) sent at t_k, (n, 2).
        duration_s: the reference's duration (the run is longer by the tail).
    """

    t_s: NDArray[np.float64]
    ref: NDArray[np.float64]
    odom: NDArray[np.float64]
    true: NDArray[np.float64]
    wheels: NDArray[np.float64]
    cmd: NDArray[np.float64]
    duration_s: float

    @property
    def error_m(self) -> NDArray[np.float64]:
        """Distance between reference and odometric position per sample."""
        d = self.ref[:, :2] - self.odom[:, :2]
        return np.asarray(np.hypot(d[:, 0], d[:, 1]), dtype=np.float64)

    def metrics(self) -> TrackingMetrics:
        """Errors against odometry (what the thesis measured), path length, wheel speeds."""
        return tracking_metrics(
            self.t_s,
            self.ref[:, :2],
            self.odom[:, :2],
            self.wheels,
            steady_until_s=self.duration_s,
        )

    def table(self) -> NDArray[np.float64]:
        """All arrays side by side, columns as in :data:`COLUMNS`."""
        th = self.odom[:, 2]
        cmd_world = np.column_stack((self.cmd[:, 0] * np.cos(th), self.cmd[:, 0] * np.sin(th)))
        return np.column_stack(
            (
                self.t_s,
                self.ref,
                self.odom,
                self.true,
                self.wheels,
                self.cmd,
                cmd_world,
                self.error_m,
            )
        )


def run_tracking(
    ref: Reference,
    controller: Controller,
    plant: DiffDrivePlant,
    tail_s: float = TAIL_S,
    blocked: Callable[[float], bool] | None = None,
) -> TrackingRun:
    """Track ``ref`` from its start pose for its duration plus ``tail_s``.

    Args:
        ref: the reference; the plant is reset to its start pose.
        controller: the tracking law (reset here).
        plant: the simulated drive (reset here; its options stay).
        tail_s: settling time after the reference ends.
        blocked: optional ``blocked(t_s)``: the robot is held (stopped dead every cycle).
    """
    dt = plant.options.cycle_s
    start = ref.start_pose
    plant.reset(start)
    controller.reset(start)
    n = int(math.floor((ref.duration_s + tail_s) / dt + 1e-9)) + 1
    t = np.arange(n, dtype=np.float64) * dt
    refs, odom, true, wheels, cmds = (np.zeros((n, k)) for k in (5, 3, 3, 2, 2))
    obs = Observation(t_s=0.0, pose=start)
    track = plant.model.track_m
    for k in range(n):
        tk = float(t[k])
        r = ref.sample(tk)
        refs[k] = (r.x_m, r.y_m, r.theta_rad, r.vx_mps, r.vy_mps)
        odom[k] = (obs.pose.x, obs.pose.y, obs.pose.theta)
        tp = plant.true_pose
        true[k] = (tp.x, tp.y, tp.theta)
        wheels[k] = (obs.left_mps, obs.right_mps)
        cmd = controller.command(tk, obs, ref)
        if isinstance(cmd, DriveCommand):
            cmds[k] = (cmd.v_mps, cmd.omega_radps)
        else:
            cmds[k] = wheels_to_body(cmd.left_mps, cmd.right_mps, track)
        obs = plant.step(cmd)
        if blocked is not None and blocked(tk):
            plant.stop_dead()
    return TrackingRun(t, refs, odom, true, wheels, cmds, ref.duration_s)
