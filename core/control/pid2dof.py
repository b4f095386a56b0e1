"""The thesis' 2-DOF PID (eq. 41 inside eq. 55), read so that it is stable and unbiased.

The thesis' law is ``U = q̇_ref + Kp [(β r − y) + (1/Ti) ∫(r − y) + Td d/dt(γ r − y)]`` with
Kp = 2.99, Ti = 1.25 s, Td = 0.20 s, β = 0.21, γ = 0. Taken literally it fails twice:

* β on absolute positions: when the robot is on the reference (y = r) the proportional
  term still asks for ``Kp (β − 1) r``, a velocity that grows with the distance from the
  origin; the integral can cancel it only for a reference at rest, so a moving reference
  is followed with a lag of about ``(1 − β) Ti |ṙ|`` (0.15 m on the 40 s circle);
* Kp = 2.99 closes the X-Y loop well beyond what the heading loop of the (Ẋ, Ẏ) → (v, ω)
  mapping, the wheel lag and the firmware's rotational ramp allow: on the default plant it
  diverges on every curved test (measured: 0.9-2.6 m steady errors). The gains came from a
  lag model without the integrator (see :mod:`core.control.design`).

The reading implemented here:

* the set-point weights act on the reference's *step* - the offset between where the
  reference starts and where the robot starts - and not on the smooth motion that the
  feed-forward ``q̇_ref`` already carries. That is what set-point weighting is for
  (softening the response to a set-point jump without a derivative kick); for a reference
  that starts at the robot, as all the thesis' tests do, the law is then a PID on the error;
* the gains are re-designed the thesis' way on our plant: identified (:mod:`core.control.ident`)
  from the thesis' own open-loop experiment - 3 m along x in 30 s, feed-forward only -
  as an integrator with a 0.27 s lag and a 0.23 s dead time (fit 99.99 %), then placed by
  :func:`core.control.design.design_two_dof` for the thesis' specification (ζ = 1,
  settling 5 s; the dead time lumped into τ = 0.50 s, third pole at 1/τ): Kp = 1.92,
  Ti = 3.00 s, Td = 0.41 s, β = 0.17, γ = 0. The commands that redo it::

      carga track --shape line --to 3,0 --duration 30 --controller pid \\
          --param kp=0 --param ti_s=0 --param td_s=0 --csv ol.csv
      carga ident --csv ol.csv --model integrator_lag
      carga design --model integrator_lag --gain 1 --tau 0.269 --delay 0.228

  The literal gains remain available as parameters (and diverge, as said).
"""

from __future__ import annotations

from pydantic.dataclasses import dataclass

from core.control.base import ControllerSpec, param
from core.control.mapping import Mapping
from core.control.pid import PidParams, XYPid
from core.params import PARAMS_CONFIG
from core.robot import RobotModel


@dataclass(frozen=True, config=PARAMS_CONFIG)
class Pid2DofParams(PidParams):
    """The 2-DOF PID: the XY PID's options with re-designed gains and set-point weights."""

    kp: float = param(1.92, "proportional gain Kp; the thesis printed 2.99", unit="1/s", ge=0)
    ti_s: float = param(3.00, "integral time Ti; the thesis printed 1.25", unit="s", ge=0)
    td_s: float = param(0.41, "derivative time Td; the thesis printed 0.20", unit="s", ge=0)
    beta: float = param(0.17, "set-point weight β on the reference's start step")
    gamma: float = param(0.0, "set-point weight γ (derivative) on the reference's start step")
    heading_gain_ps: float = param(1.0, "turn rate per radian of heading error", unit="1/s")
    mapping: Mapping = param("sound", "(Ẋ,Ẏ)→(v,ω): 'sound' or the thesis' eq. 25-26")
    wheels: Mapping = param("sound", "(v,ω)→wheels: 'sound' inverse or the thesis' eq. 34")
    feedforward: bool = param(True, "add the reference velocity q̇_ref (eq. 55)")
    anti_windup: bool = param(True, "conditional integration while the command saturates")


def build(model: RobotModel, cycle_s: float, params: Pid2DofParams) -> XYPid:
    """Registry factory."""
    return XYPid(model, cycle_s, params)


SPEC = ControllerSpec(
    name="pid2dof",
    summary="thesis 2-DOF PID (eq. 41) with weights on the start step, gains re-designed "
    "on the identified plant",
    params=Pid2DofParams,
    build=build,
)
