"""The thesis' PID tracking law with velocity feed-forward (eq. 54-55), on X and Y separately.

``U = q̇_ref + Kp (e_p + (1/Ti) ∫ e dt + Td d e_d/dt)``, ``e = q_ref − q`` (odometric), then
``U = (Ẋ, Ẏ)`` goes to (v, ω) through :mod:`core.control.mapping` and is saturated to the
robot's limits. Gains by the thesis' pole placement (digest §5, :mod:`core.control.design`):
Kp = 0.64, Ti = 2.42 s, Td = 0.65 s.

The same class carries the 2-DOF set-point weights β and γ (``e_p``, ``e_d``) that
:mod:`core.control.pid2dof` uses; with β = γ = 1, as here, it is the plain PID.

Anti-windup by conditional integration: while the command is clipped at the robot's limits
the integral only takes the part of the error that unwinds it, and its contribution is kept
below the top speed, so a run that saturated (too fast a reference, a blocked robot)
recovers without a wound-up overshoot.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from pydantic.dataclasses import dataclass

from core.control.base import Command, ControllerSpec, param
from core.control.mapping import Mapping, saturation_ratio, to_command, velocity_to_body
from core.geometry import Pose
from core.messages import Observation
from core.params import PARAMS_CONFIG
from core.robot import RobotModel
from core.trajectory import Reference


@dataclass(frozen=True, config=PARAMS_CONFIG)
class PidParams:
    """Gains and options of the XY PID (and of the 2-DOF PID, which adds weights)."""

    kp: float = param(0.64, "proportional gain Kp", unit="1/s", ge=0)
    ti_s: float = param(2.42, "integral time Ti; 0 disables the integral", unit="s", ge=0)
    td_s: float = param(0.65, "derivative time Td", unit="s", ge=0)
    beta: float = param(1.0, "set-point weight β on the proportional term (2-DOF)")
    gamma: float = param(1.0, "set-point weight γ on the derivative term (2-DOF)")
    heading_gain_ps: float = param(1.0, "turn rate per radian of heading error", unit="1/s")
    mapping: Mapping = param("sound", "(Ẋ,Ẏ)→(v,ω): 'sound' or the thesis' eq. 25-26")
    wheels: Mapping = param("sound", "(v,ω)→wheels: 'sound' inverse or the thesis' eq. 34")
    feedforward: bool = param(True, "add the reference velocity q̇_ref (eq. 55)")
    anti_windup: bool = param(True, "conditional integration while the command saturates")


class XYPid:
    """Eq. 55 on X and Y with set-point weights, saturation and anti-windup.

    The weights act on the reference's *step*: the offset between where the reference
    starts and where the robot starts (see :mod:`core.control.pid2dof` for why).
    """

    def __init__(self, model: RobotModel, cycle_s: float, params: PidParams) -> None:
        self.model, self.dt, self.p = model, cycle_s, params
        #: optional filter on the commanded world velocity U before the (v, ω) mapping (the
        #: navigator puts the thesis' impedance deflection, eq. 52, here)
        self.velocity_filter: Callable[[float, float], tuple[float, float]] | None = None
        self.reset(Pose())

    def reset(self, start: Pose) -> None:
        self._start = start
        self._offset: tuple[float, float] | None = None
        self._integral = [0.0, 0.0]
        self._prev_ed: tuple[float, float] | None = None
        self._saturated = False

    def command(self, t_s: float, obs: Observation, ref: Reference) -> Command:
        p, pose = self.p, obs.pose
        r = ref.sample(t_s)
        if self._offset is None:
            r0 = ref.sample(0.0)
            self._offset = (r0.x_m - self._start.x, r0.y_m - self._start.y)
        e = (r.x_m - pose.x, r.y_m - pose.y)
        ep = tuple(e[i] - (1.0 - p.beta) * self._offset[i] for i in range(2))
        ed = tuple(e[i] - (1.0 - p.gamma) * self._offset[i] for i in range(2))
        prev = self._prev_ed or ed
        self._prev_ed = (ed[0], ed[1])
        ff = (r.vx_mps, r.vy_mps) if p.feedforward else (0.0, 0.0)
        ki = p.kp / p.ti_s if p.ti_s > 0 else 0.0
        self._integrate(e, ki)
        u = [
            ff[i]
            + p.kp * ep[i]
            + ki * self._integral[i]
            + p.kp * p.td_s * (ed[i] - prev[i]) / self.dt
            for i in range(2)
        ]
        if self.velocity_filter is not None:
            u = list(self.velocity_filter(u[0], u[1]))
        v, w = velocity_to_body(u[0], u[1], pose.theta, p.heading_gain_ps, p.mapping)
        self._saturated = saturation_ratio(v, w, self.model) < 1.0
        return to_command(v, w, self.model, p.wheels)

    def _integrate(self, e: tuple[float, float], ki: float) -> None:
        if ki == 0.0:
            return
        for i in range(2):
            step = e[i] * self.dt
            # while clipped, integrate only what unwinds the integral
            if self.p.anti_windup and self._saturated and step * self._integral[i] > 0:
                continue
            self._integral[i] += step
        if self.p.anti_windup:
            # the integral alone never asks for more than the top speed
            cap = self.model.max_speed_mps / ki
            norm = math.hypot(*self._integral)
            if norm > cap:
                self._integral = [c * cap / norm for c in self._integral]


def build(model: RobotModel, cycle_s: float, params: PidParams) -> XYPid:
    """Registry factory."""
    return XYPid(model, cycle_s, params)


SPEC = ControllerSpec(
    name="pid",
    summary="thesis PID on X and Y with feed-forward (eq. 55), Kp 0.64, Ti 2.42 s, Td 0.65 s",
    params=PidParams,
    build=build,
)
