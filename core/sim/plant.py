"""A P3-DX drive plant that behaves like MobileSim or the real robot, not an ideal unicycle.

One :meth:`DiffDrivePlant.step` is one ARCOS cycle (100 ms by default): the command sent
now reaches the firmware one cycle later; the firmware quantizes it to the units the link
carries, ramps its (v, ω) set-point at the acceleration limits (in VEL2 mode too), and the
wheels follow that set-point through a first-order lag, no faster than the motors can push
the robot's mass plus payload. The true pose moves with the wheels' ground speed (after
slip); the odometric pose, which is all the robot reports, integrates the encoders.

Assumptions (not in our sources, all configurable in :class:`PlantOptions`):

* acceleration 300 mm/s² and 100 °/s² (ARIA's fallback without CONFIG is 1000 mm/s²);
* wheel lag 0.25 s, from the thesis' identification (integrator plus a 0.23-0.26 s lag);
* the motors accelerate the bare 9 kg robot at up to 0.75 m/s²; a payload scales that down
  by robot mass / total mass, so above about 14 kg it binds before the firmware's ramp
  (17 kg leaves 0.26 m/s²).
"""

from __future__ import annotations

import math
import random
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Literal

from core.calibration.umbmark import umbmark_wheel_factors
from core.errors import InvalidParameter
from core.geometry import Pose
from core.messages import DriveCommand, Observation, WheelCommand
from core.robot import P3DX, RobotModel, body_to_wheels, integrate_arc, wheels_to_body

CommandMode = Literal["vel_rvel", "vel2"]

#: ARCOS VEL2 unit: ARIA's Vel2Divisor for the p3dx (``params/p3dx.p``), mm/s per unit.
VEL2_UNIT_MPS = 0.020
#: VEL2 carries each wheel in a signed byte.
VEL2_MAX_UNITS = 127
#: Plausible range of E_d and E_b: beyond a few percent a robot is broken (a flat tyre, a
#: loose wheel), not uncalibrated; the bounds only catch typing errors such as 1.5 for 1.005.
SYSTEMATIC_RANGE = (0.8, 1.25)


@dataclass(frozen=True)
class PlantOptions:
    """How the simulated robot departs from an ideal unicycle.

    Args:
        command_mode: ``"vel_rvel"`` (VEL at 1 mm/s + RVEL at 1 °/s) or ``"vel2"`` (per wheel
            at 20 mm/s, as the thesis' ``setwheelvels`` drove it).
        cycle_s: the firmware's command/SIP cycle.
        latency_cycles: cycles between sending a command and the firmware using it.
        substeps: integration steps per cycle.
        accel_mps2: translational acceleration limit of the firmware's set-point ramp.
        decel_mps2: translational deceleration limit.
        rot_accel_radps2: rotational acceleration limit.
        rot_decel_radps2: rotational deceleration limit.
        wheel_lag_s: time constant of the wheels following their set-point (0 = none).
        motor_accel_mps2: wheel acceleration the motors reach with no payload.
        payload_kg: carried mass (0 to the model's rated payload).
        odom_noise_frac: standard deviation of each encoder's error per cycle, as a fraction
            of the distance its wheel travelled in it (left and right drawn independently).
        slip_frac: mean fraction of wheel travel lost to slip (true motion < encoder count).
        slip_noise_frac: standard deviation of each wheel's slip fraction per cycle (left and
            right drawn independently, so slip noise turns the robot).
        wheel_diameter_ratio: UMBmark ``E_d`` = D_right / D_left of the true wheels, their
            mean kept nominal (1.0 = ideal; above 1 the robot curves left on a straight).
        track_scale: UMBmark ``E_b`` = true effective track / nominal track (1.0 = ideal;
            above 1 every turn falls short by the factor 1/E_b).
        battery_v: reported battery voltage.
        seed: seed of every random draw (the plant is deterministic for a seed).
    """

    command_mode: CommandMode = "vel_rvel"
    cycle_s: float = 0.1
    latency_cycles: int = 1
    substeps: int = 5
    accel_mps2: float = 0.3
    decel_mps2: float = 0.3
    rot_accel_radps2: float = math.radians(100.0)
    rot_decel_radps2: float = math.radians(100.0)
    wheel_lag_s: float = 0.25
    motor_accel_mps2: float = 0.75
    payload_kg: float = 0.0
    odom_noise_frac: float = 0.0
    slip_frac: float = 0.0
    slip_noise_frac: float = 0.0
    battery_v: float = 13.0
    seed: int = 0
    wheel_diameter_ratio: float = 1.0
    track_scale: float = 1.0

    def __post_init__(self) -> None:
        for name in (
            "cycle_s",
            "accel_mps2",
            "decel_mps2",
            "rot_accel_radps2",
            "rot_decel_radps2",
            "motor_accel_mps2",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InvalidParameter(
                    f"plant option {name} must be a positive number; got {value}"
                )
        for name in (
            "wheel_lag_s",
            "payload_kg",
            "odom_noise_frac",
            "slip_frac",
            "slip_noise_frac",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise InvalidParameter(f"plant option {name} must be a number ≥ 0; got {value}")
        if self.slip_frac >= 1.0:
            raise InvalidParameter(
                f"plant option slip_frac is the fraction of travel lost (0 ≤ slip_frac < 1); "
                f"got {self.slip_frac}"
            )
        low, high = SYSTEMATIC_RANGE
        for name in ("wheel_diameter_ratio", "track_scale"):
            value = getattr(self, name)
            if not (math.isfinite(value) and low <= value <= high):
                raise InvalidParameter(
                    f"plant option {name} is a ratio near 1.0 (1.0 = ideal, 1.003 = 0.3 % "
                    f"larger), allowed {low} to {high}; got {value}"
                )
        if self.command_mode not in ("vel_rvel", "vel2"):
            raise InvalidParameter(
                f"command_mode must be 'vel_rvel' or 'vel2'; got {self.command_mode!r}"
            )
        if self.latency_cycles < 0 or self.substeps < 1:
            raise InvalidParameter("latency_cycles must be ≥ 0 and substeps ≥ 1")

    @property
    def wheel_scales(self) -> tuple[float, float]:
        """(left, right) true travel per nominal encoder metre (UMBmark's c_L, c_R)."""
        return umbmark_wheel_factors(self.wheel_diameter_ratio)


#: Named plants. ``ideal`` is ``PlantOptions()`` exactly (perfect geometry, no noise; the
#: thesis tracking experiment and every pinned result use it). ``uncalibrated`` is an
#: assumption, not a measurement, chosen from these reasons:
#:
#: * ``track_scale`` 1.015: the nominal 0.357 m track is derived from DiffConvFactor, not
#:   measured, and a pneumatic tyre's contact patch is centimetres wide, so the effective
#:   track of an uncalibrated robot is off by 1-2 % (issue 11, localization notes);
#: * ``wheel_diameter_ratio`` 1.003: tyre pressure and wear make the rolling diameters differ
#:   by a few tenths of a percent (UMBmark's order of magnitude); 0.3 % curves a 4 m straight
#:   by about 1.9°;
#: * ``odom_noise_frac`` and ``slip_noise_frac`` 0.01 per cycle and per wheel: the 1 % the issue
#:   tried on the warehouse map; no mean slip, since a scale error is what TicksMM calibrates
#:   and MCL assumes zero-mean noise.
PLANT_PROFILES: Mapping[str, PlantOptions] = MappingProxyType(
    {
        "ideal": PlantOptions(),
        "uncalibrated": PlantOptions(
            wheel_diameter_ratio=1.003,
            track_scale=1.015,
            odom_noise_frac=0.01,
            slip_noise_frac=0.01,
        ),
    }
)

#: What applying a profile keeps from the options it is applied to (the run, not the robot).
PROFILE_KEEPS = ("payload_kg", "seed", "command_mode")


def plant_profile(name: str) -> PlantOptions:
    """The named profile's options; an unknown name is an error that lists the known ones."""
    try:
        return PLANT_PROFILES[name]
    except KeyError:
        known = ", ".join(PLANT_PROFILES)
        raise InvalidParameter(f"unknown plant profile {name!r}; known: {known}") from None


def with_profile(options: PlantOptions, name: str) -> PlantOptions:
    """``options`` turned into profile ``name``, keeping its payload, seed and command mode."""
    return replace(plant_profile(name), **{k: getattr(options, k) for k in PROFILE_KEEPS})


def profile_name(options: PlantOptions) -> str:
    """The profile ``options`` is (ignoring payload, seed and command mode), else ``"custom"``."""
    for name in PLANT_PROFILES:
        if with_profile(options, name) == options:
            return name
    return "custom"


def quantize_vel_rvel(cmd: DriveCommand) -> tuple[float, float]:
    """(v, ω) as VEL (integer mm/s) and RVEL (integer °/s) carry them."""
    return round(cmd.v_mps * 1000.0) / 1000.0, math.radians(round(math.degrees(cmd.omega_radps)))


def quantize_vel2(left_mps: float, right_mps: float) -> tuple[float, float]:
    """Wheel speeds as VEL2 carries them: signed bytes of 20 mm/s, clipped to ±127."""

    def one(v: float) -> float:
        units = max(-VEL2_MAX_UNITS, min(VEL2_MAX_UNITS, round(v / VEL2_UNIT_MPS)))
        return units * VEL2_UNIT_MPS

    return one(left_mps), one(right_mps)


def _ramp(current: float, target: float, accel: float, decel: float, dt: float) -> float:
    """Move ``current`` toward ``target`` at most ``accel`` (speeding up) or ``decel`` per s."""
    speeding_up = target * current >= 0 and abs(target) > abs(current)
    step = (accel if speeding_up else decel) * dt
    delta = target - current
    return target if abs(delta) <= step else current + math.copysign(step, delta)


@dataclass
class _State:
    true_pose: Pose
    odom_pose: Pose
    t_s: float = 0.0
    v_set: float = 0.0
    w_set: float = 0.0
    left: float = 0.0
    right: float = 0.0
    pending: deque[tuple[float, float]] = field(default_factory=deque)


class DiffDrivePlant:
    """The simulated P3-DX drive; deterministic for ``options.seed``.

    Args:
        model: robot geometry and limits.
        options: departures from the ideal (see :class:`PlantOptions`).
        start: initial pose (true and odometric).
    """

    def __init__(
        self, model: RobotModel = P3DX, options: PlantOptions | None = None, start: Pose = Pose()
    ) -> None:
        self.model = model
        self.options = options or PlantOptions()
        if self.options.payload_kg > model.max_payload_kg:
            raise InvalidParameter(
                f"payload {self.options.payload_kg} kg exceeds the {model.name}'s rated "
                f"{model.max_payload_kg} kg"
            )
        self._rng = random.Random(self.options.seed)
        self.reset(start)

    @property
    def wheel_accel_mps2(self) -> float:
        """The motors' wheel acceleration limit with the current payload (from ``options``,
        which a simulator may replace between cycles, e.g. when a load goes on)."""
        mass = self.model.mass_kg
        return self.options.motor_accel_mps2 * mass / (mass + self.options.payload_kg)

    def reset(self, pose: Pose = Pose()) -> None:
        """Put the robot at rest at ``pose`` (true and odometric), with no pending command."""
        self._s = _State(true_pose=pose, odom_pose=pose)
        for _ in range(self.options.latency_cycles):
            self._s.pending.append((0.0, 0.0))

    @property
    def true_pose(self) -> Pose:
        """Where the robot really is."""
        return self._s.true_pose

    @property
    def odom_pose(self) -> Pose:
        """Where the robot believes it is."""
        return self._s.odom_pose

    @property
    def t_s(self) -> float:
        """Simulated time since the last reset."""
        return self._s.t_s

    def set_true_pose(self, pose: Pose) -> None:
        """Move the robot (as MobileSim's SIM_SET_POSE does) without touching odometry."""
        self._s.true_pose = pose

    def _target(self, cmd: DriveCommand | WheelCommand) -> tuple[float, float]:
        """The (v, ω) set-point target the firmware derives from a command."""
        track = self.model.track_m
        if self.options.command_mode == "vel2":
            if isinstance(cmd, DriveCommand):
                left, right = body_to_wheels(cmd.v_mps, cmd.omega_radps, track)
            else:
                left, right = cmd.left_mps, cmd.right_mps
            return wheels_to_body(*quantize_vel2(left, right), track)
        if isinstance(cmd, WheelCommand):
            cmd = DriveCommand(*wheels_to_body(cmd.left_mps, cmd.right_mps, track))
        v, w = quantize_vel_rvel(cmd)
        m = self.model
        return max(-m.max_speed_mps, min(m.max_speed_mps, v)), max(
            -m.max_rot_speed_radps, min(m.max_rot_speed_radps, w)
        )

    def stop_dead(self) -> None:
        """A contact stopped the robot: wheels and firmware set-points drop to zero."""
        s = self._s
        s.v_set = s.w_set = s.left = s.right = 0.0

    def _ground_fractions(self) -> tuple[float, float]:
        """(left, right) ground travel per encoder metre this cycle: diameter × (1 − slip).

        Each wheel draws its own slip, once per cycle (``slip_noise_frac`` is per cycle).
        """
        o = self.options
        scale_left, scale_right = o.wheel_scales
        slip_left = slip_right = o.slip_frac
        if o.slip_noise_frac:
            slip_left += self._rng.gauss(0.0, o.slip_noise_frac)
            slip_right += self._rng.gauss(0.0, o.slip_noise_frac)
        return scale_left * max(0.0, 1.0 - slip_left), scale_right * max(0.0, 1.0 - slip_right)

    def step(self, cmd: DriveCommand | WheelCommand) -> Observation:
        """Send ``cmd`` (used by the firmware after the latency) and advance one cycle.

        Returns the SIP at the end of the cycle.
        """
        o, s, m = self.options, self._s, self.model
        s.pending.append(self._target(cmd))
        v_target, w_target = s.pending.popleft()
        dt = o.cycle_s / o.substeps
        lag = 1.0 - math.exp(-dt / o.wheel_lag_s) if o.wheel_lag_s > 0 else 1.0
        max_dv = self.wheel_accel_mps2 * dt
        keep_left, keep_right = self._ground_fractions()
        true_track = m.track_m * o.track_scale
        enc_left = enc_right = 0.0
        for _ in range(o.substeps):
            s.v_set = _ramp(s.v_set, v_target, o.accel_mps2, o.decel_mps2, dt)
            s.w_set = _ramp(s.w_set, w_target, o.rot_accel_radps2, o.rot_decel_radps2, dt)
            left_set, right_set = body_to_wheels(s.v_set, s.w_set, m.track_m)
            s.left += max(-max_dv, min(max_dv, (left_set - s.left) * lag))
            s.right += max(-max_dv, min(max_dv, (right_set - s.right) * lag))
            # the firmware servoes encoder speed; the ground sees true diameters, slip, track
            v_true, w_true = wheels_to_body(s.left * keep_left, s.right * keep_right, true_track)
            s.true_pose = integrate_arc(s.true_pose, v_true, w_true, dt)
            enc_left += s.left * dt
            enc_right += s.right * dt
        if o.odom_noise_frac:
            enc_left += self._rng.gauss(0.0, o.odom_noise_frac * abs(enc_left))
            enc_right += self._rng.gauss(0.0, o.odom_noise_frac * abs(enc_right))
        # the encoders' travel over the cycle, integrated as one arc (as the firmware does)
        d, dth = wheels_to_body(enc_left, enc_right, m.track_m)
        s.odom_pose = integrate_arc(s.odom_pose, d / o.cycle_s, dth / o.cycle_s, o.cycle_s)
        s.t_s += o.cycle_s
        left_mps, right_mps = enc_left / o.cycle_s, enc_right / o.cycle_s
        v, w = wheels_to_body(left_mps, right_mps, m.track_m)
        return Observation(
            t_s=s.t_s,
            pose=s.odom_pose,
            v_mps=v,
            omega_radps=w,
            left_mps=left_mps,
            right_mps=right_mps,
            battery_v=o.battery_v,
        )
