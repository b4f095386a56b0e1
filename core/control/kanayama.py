"""Kanayama's unicycle tracking law with feed-forward (Kanayama, Kimura, Miyazaki, Noguchi,
"A stable tracking control method for an autonomous mobile robot", ICRA 1990).

With the reference pose expressed in the robot frame, ``(e_x, e_y, e_θ)``,

    v = v_r cos e_θ + K_x e_x
    ω = ω_r + v_r (K_y e_y + K_θ sin e_θ)

which the paper proves asymptotically stable for positive gains and v_r > 0, with critical
damping of the linearized lateral error at ``K_θ = 2 √K_y``. The command is saturated to the
robot's limits (keeping curvature); the law holds no integral, so it needs no anti-windup.
"""

from __future__ import annotations

import math

from pydantic.dataclasses import dataclass

from core.control.base import Command, ControllerSpec, param
from core.geometry import Pose, wrap_angle
from core.messages import DriveCommand, Observation
from core.params import PARAMS_CONFIG
from core.robot import RobotModel, saturate_body
from core.trajectory import Reference, ReferenceSample


@dataclass(frozen=True, config=PARAMS_CONFIG)
class KanayamaParams:
    """Gains of Kanayama's law."""

    kx_ps: float = param(1.0, "along-track gain K_x", unit="1/s", ge=0)
    ky_pm2: float = param(20.0, "cross-track gain K_y", unit="1/m²", ge=0)
    ktheta_pm: float = param(9.0, "heading gain K_θ; 2√K_y is critically damped", unit="1/m", ge=0)
    gain_speed_floor_mps: float = param(
        0.0,
        "the ω correction uses at least this speed instead of v_r (0 = the paper's law)",
        unit="m/s",
        ge=0,
    )


def posture_error(pose: Pose, r: ReferenceSample) -> tuple[float, float, float]:
    """The reference pose in the robot frame: (e_x m, e_y m, e_θ rad)."""
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    dx, dy = r.x_m - pose.x, r.y_m - pose.y
    return c * dx + s * dy, -s * dx + c * dy, wrap_angle(r.theta_rad - pose.theta)


def kanayama_law(
    err: tuple[float, float, float], v_r: float, omega_r: float, p: KanayamaParams
) -> tuple[float, float]:
    """(v m/s, ω rad/s) of Kanayama's law for a posture error and reference speeds."""
    ex, ey, eth = err
    v = v_r * math.cos(eth) + p.kx_ps * ex
    # the correction vanishes with v_r: a reference slowed or held near zero (a navigator
    # waiting for its robot) would leave a heading error uncorrected; a floor keeps it alive
    v_gain = v_r if abs(v_r) >= p.gain_speed_floor_mps else math.copysign(
        p.gain_speed_floor_mps, v_r if v_r != 0.0 else 1.0
    )  # fmt: skip
    w = omega_r + v_gain * (p.ky_pm2 * ey + p.ktheta_pm * math.sin(eth))
    return v, w


class Kanayama:
    """Kanayama's law on the odometric pose, reference sampled at the current time."""

    def __init__(self, model: RobotModel, cycle_s: float, params: KanayamaParams) -> None:
        self.model, self.p = model, params

    def reset(self, start: Pose) -> None:
        """The law is static: nothing to forget."""

    def command(self, t_s: float, obs: Observation, ref: Reference) -> Command:
        r = ref.sample(t_s)
        v, w = kanayama_law(posture_error(obs.pose, r), r.v_mps, r.omega_radps, self.p)
        return DriveCommand(*saturate_body(v, w, self.model))


def build(model: RobotModel, cycle_s: float, params: KanayamaParams) -> Kanayama:
    """Registry factory."""
    return Kanayama(model, cycle_s, params)


SPEC = ControllerSpec(
    name="kanayama",
    summary="Kanayama et al. 1990 unicycle tracking law with feed-forward",
    params=KanayamaParams,
    build=build,
)
