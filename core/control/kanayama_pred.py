"""Kanayama's law made aware of the drive's latency, acceleration ramps and wheel lag.

Each cycle it

1. feeds forward the (v, ω) set-point that makes lagging wheels follow the reference:
   ``v_r + τ v̇_r`` and ``ω_r + τ ω̇_r`` (the inverse of the first-order lag), sampled at the
   middle of the cycle in which the command will act (one cycle of latency later);
2. predicts, with :class:`~core.control.predict.DrivePredictor`, where the robot will be
   ``horizon_s`` ahead if it is sent those feed-forward commands, starting from the
   odometric pose and the commands already in flight;
3. applies Kanayama's correction (:mod:`core.control.kanayama`) to the *predicted* posture
   error against the reference at that future time, so the feedback acts on the error its
   command can still change instead of one the delay has already fixed.

It is a one-shot receding-horizon law (the prediction of a small MPC without the
optimization). The command is saturated to the robot's limits.
"""

from __future__ import annotations

from pydantic.dataclasses import dataclass

from core.control.base import Command, ControllerSpec, param
from core.control.kanayama import KanayamaParams, kanayama_law, posture_error
from core.control.predict import NOMINAL_LAG_S, DrivePredictor
from core.geometry import Pose
from core.messages import DriveCommand, Observation
from core.params import PARAMS_CONFIG
from core.robot import RobotModel, saturate_body
from core.trajectory import Reference

#: Bounds that keep one controller step cheap: the prediction costs horizon_s / cycle_s
#: model steps per cycle, so an unbounded horizon would stall the control loop (ours).
MAX_HORIZON_S = 5.0
MAX_LAG_S = 5.0
MAX_LATENCY_CYCLES = 20


@dataclass(frozen=True, config=PARAMS_CONFIG)
class KanayamaPredParams:
    """Gains of the predictive Kanayama law and its drive model."""

    kx_ps: float = param(2.0, "along-track gain K_x", unit="1/s", ge=0)
    ky_pm2: float = param(40.0, "cross-track gain K_y", unit="1/m²", ge=0)
    ktheta_pm: float = param(12.6, "heading gain K_θ", unit="1/m", ge=0)
    gain_speed_floor_mps: float = param(
        0.0,
        "the ω correction uses at least this speed instead of v_r (0 = Kanayama's law)",
        unit="m/s",
        ge=0,
    )
    lag_s: float = param(
        NOMINAL_LAG_S,
        "wheel lag of the drive model; the thesis identified ~0.25",
        unit="s",
        ge=0,
        le=MAX_LAG_S,
    )
    latency_cycles: int = param(
        1, "command latency of the drive model", unit="cycles", ge=0, le=MAX_LATENCY_CYCLES
    )
    horizon_s: float = param(
        0.4, "how far ahead the posture error is predicted", unit="s", ge=0, le=MAX_HORIZON_S
    )
    lag_feedforward: bool = param(True, "feed forward τ·(v̇_r, ω̇_r) to cancel the wheel lag")


class KanayamaPred:
    """Feed-forward through the lag, prediction over the delay, Kanayama on the prediction."""

    def __init__(self, model: RobotModel, cycle_s: float, params: KanayamaPredParams) -> None:
        self.model, self.dt, self.p = model, cycle_s, params
        self.gains = KanayamaParams(
            params.kx_ps, params.ky_pm2, params.ktheta_pm, params.gain_speed_floor_mps
        )
        self.predictor = DrivePredictor(model, cycle_s, params.lag_s, params.latency_cycles)
        self.steps = max(1, round(params.horizon_s / cycle_s))
        self.reset(Pose())

    def reset(self, start: Pose) -> None:
        self.predictor.reset()
        self._started = False

    def _feedforward(self, ref: Reference, t_s: float) -> tuple[float, float]:
        """The set-point that makes the lagging wheels follow the reference at ``t_s``."""
        r = ref.sample(t_s)
        if not self.p.lag_feedforward:
            return r.v_mps, r.omega_radps
        h = 0.5 * self.dt
        before, after = ref.sample(t_s - h), ref.sample(t_s + h)
        tau = self.p.lag_s
        dv = (after.v_mps - before.v_mps) / (2 * h)
        dw = (after.omega_radps - before.omega_radps) / (2 * h)
        return r.v_mps + tau * dv, r.omega_radps + tau * dw

    def command(self, t_s: float, obs: Observation, ref: Reference) -> Command:
        if self._started:
            self.predictor.observe(obs.left_mps, obs.right_mps)
        self._started = True
        # a command sent at t acts over [t + latency, t + latency + cycle]
        act = self.p.latency_cycles * self.dt + 0.5 * self.dt
        future = [self._feedforward(ref, t_s + j * self.dt + act) for j in range(self.steps)]
        pose, _ = self.predictor.predict(obs.pose, future)
        t_pred = t_s + self.steps * self.dt
        r = ref.sample(t_pred)
        err = posture_error(pose, r)
        v_fb, w_fb = kanayama_law(err, r.v_mps, r.omega_radps, self.gains)
        v = future[0][0] + v_fb - r.v_mps
        w = future[0][1] + w_fb - r.omega_radps
        v, w = saturate_body(v, w, self.model)
        self.predictor.send(v, w)
        return DriveCommand(v, w)


def build(model: RobotModel, cycle_s: float, params: KanayamaPredParams) -> KanayamaPred:
    """Registry factory."""
    return KanayamaPred(model, cycle_s, params)


SPEC = ControllerSpec(
    name="kanayama-pred",
    summary="Kanayama law on the pose predicted over latency and wheel lag, lag-inverse "
    "feed-forward",
    params=KanayamaPredParams,
    build=build,
)
