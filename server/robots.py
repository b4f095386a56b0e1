"""One async ``Robot`` interface over two backends: an ARCOS robot and an in-process simulator.

``ArcosRobot`` drives a real P3-DX (``serial://``) or any ARCOS simulator (``tcp://``) through
``ArcosClient``. ``SimRobot`` steps the same simulated firmware the sim-server serves, on the
asyncio clock: one observation per simulated cycle, ``speed`` simulated seconds per real second,
so a control loop paced by observations keeps its period in simulated time.
"""

from __future__ import annotations

import asyncio
import contextlib
import math
from abc import ABC, abstractmethod
from collections.abc import AsyncIterator
from dataclasses import replace
from pathlib import Path

from core.errors import RobotLinkError
from core.geometry import Pose, angle_diff
from core.messages import Observation
from server.arcos.client import ArcosClient, ClientOptions, finite_speeds
from server.arcos.firmware import SimFirmware
from server.arcos.sim_world import build_simulated_robot
from server.arcos.state import RobotState
from server.broadcast import Broadcast
from server.motion import approach_speed


class Robot(ABC):
    """A differential-drive robot seen from the navigation runtime (SI units)."""

    #: simulated (or robot) seconds between observations
    cycle_s: float = 0.1

    @abstractmethod
    async def connect(self) -> None:
        """Connect (and switch the motors on); raises :class:`RobotLinkError`."""

    @property
    @abstractmethod
    def link_up(self) -> bool:
        """The link is open and reports arrive. While it is down, commands raise
        :class:`RobotLinkError` at once and the backend reconnects by itself (if it can)."""

    @property
    @abstractmethod
    def state(self) -> Observation | None:
        """The latest observation, ``None`` before the first."""

    @abstractmethod
    def observations(self) -> AsyncIterator[Observation]:
        """Every observation from now on, one per cycle."""

    @abstractmethod
    async def next_observation(self, timeout_s: float = 2.0) -> Observation:
        """The next observation; :class:`RobotLinkError` if none comes in time."""

    @abstractmethod
    async def drive(self, v_mps: float, omega_radps: float) -> None:
        """Body velocity command, held until the next one."""

    @abstractmethod
    async def set_wheels(self, left_mps: float, right_mps: float) -> None:
        """Per-wheel speed command."""

    @abstractmethod
    async def stop(self) -> None:
        """Zero velocity at the deceleration limits."""

    @abstractmethod
    async def estop(self) -> None:
        """Stop as hard as the robot can."""

    @abstractmethod
    async def close(self) -> None:
        """Stop and disconnect."""

    async def set_payload(self, payload_kg: float) -> None:
        """Tell the robot what load it carries, in kg (a real robot carries the real load and
        ignores this; the simulator's drive gets heavier)."""
        return None


class ArcosRobot(Robot):
    """A robot behind an ARCOS link (``tcp://host:port`` or ``serial:///dev/…?baud=N``).

    By default the client reconnects by itself with back-off when the link drops (the robot
    is told to STOP first; motion stays stopped until the next command after the link is back).
    Observation time runs on across reconnects, so the runtime's clock never steps back.
    """

    def __init__(self, url: str, options: ClientOptions | None = None) -> None:
        self.client = ArcosClient(url, options or ClientOptions(reconnect=True))
        self._t0 = 0.0
        self._seq_base = 0
        self._last_seq = 0

    @property
    def link_up(self) -> bool:
        return self.client.connected

    @property
    def sonar_count(self) -> int:
        """Number of sonars in the robot's parameters."""
        return len(self.client.params.sonar_poses)

    def _obs(self, s: RobotState) -> Observation:
        # robot time: one firmware cycle per SIP. The host's arrival time would run slow
        # against a simulator served faster than real time, and jitters on a real link.
        # A new session counts SIPs from 1 again: carry on from the last one.
        if s.seq < self._last_seq:
            self._seq_base += self._last_seq
        self._last_seq = s.seq
        obs = s.observation(self.sonar_count, self._t0)
        return replace(obs, t_s=(self._seq_base + s.seq) * self.cycle_s)

    async def connect(self) -> None:
        await self.client.connect()
        first = self.client.state
        self._t0 = first.t_s if first is not None else 0.0
        c = self.client.config
        if c is not None and c.sip_cycle_ms:
            self.cycle_s = c.sip_cycle_ms / 1000.0
        await self.client.enable_motors(True)
        await self.client.sonar(True)

    @property
    def state(self) -> Observation | None:
        s = self.client.state
        return None if s is None else self._obs(s)

    async def observations(self) -> AsyncIterator[Observation]:
        async for s in self.client.subscribe():
            yield self._obs(s)

    async def next_observation(self, timeout_s: float = 2.0) -> Observation:
        if not self.client.connected:  # refused at once: no report can come while it is down
            raise RobotLinkError(f"no robot state: {self.client.link_detail}")
        return self._obs(await self.client.next_state(timeout_s))

    async def drive(self, v_mps: float, omega_radps: float) -> None:
        await self.client.drive(v_mps, omega_radps)

    async def set_wheels(self, left_mps: float, right_mps: float) -> None:
        await self.client.set_wheels(left_mps, right_mps)

    async def stop(self) -> None:
        await self.client.stop()

    async def estop(self) -> None:
        await self.client.estop()

    async def close(self) -> None:
        await self.client.close()


class SimRobot(Robot):
    """The simulated P3-DX in process, stepped by the asyncio clock.

    Args:
        firmware: the simulated firmware (``None``: an empty 20 × 20 m room).
        speed: simulated seconds per real second.
        map_path: map for the default firmware.
        world_path: world (extra obstacles) for the default firmware.
    """

    def __init__(
        self,
        firmware: SimFirmware | None = None,
        speed: float = 1.0,
        map_path: Path | str | None = None,
        world_path: Path | str | None = None,
    ) -> None:
        if not (math.isfinite(speed) and speed > 0):
            raise ValueError(f"speed must be a positive number; got {speed}")
        if firmware is None:
            firmware = SimFirmware(*build_simulated_robot(map_path, world_path))
        self.firmware = firmware
        self.speed = speed
        self.cycle_s = firmware.body.plant.options.cycle_s
        self._stream: Broadcast[Observation] = Broadcast()
        self._task: asyncio.Task[None] | None = None

    @property
    def true_pose(self) -> Pose:
        """Where the simulated robot really is."""
        return self.firmware.body.true_pose

    async def connect(self) -> None:
        if self._task is None:
            self.firmware.enable(True)
            self._task = asyncio.create_task(self._run())

    async def _run(self) -> None:
        period = self.cycle_s / self.speed
        next_t = asyncio.get_running_loop().time()
        while True:
            self._stream.publish(self.firmware.step().obs)
            next_t += period
            await asyncio.sleep(max(0.0, next_t - asyncio.get_running_loop().time()))

    @property
    def link_up(self) -> bool:
        return self._task is not None and not self._task.done()

    def _require(self) -> None:
        if self._task is None:
            raise RobotLinkError("the simulated robot is not connected; call connect() first")

    @property
    def state(self) -> Observation | None:
        return self._stream.latest

    def observations(self) -> AsyncIterator[Observation]:
        return self._stream.subscribe()

    async def next_observation(self, timeout_s: float = 2.0) -> Observation:
        self._require()
        try:
            return await self._stream.next(timeout_s)
        except TimeoutError:
            raise RobotLinkError(f"no observation within {timeout_s:g} s") from None

    async def drive(self, v_mps: float, omega_radps: float) -> None:
        self._require()
        if not finite_speeds("drive", v_mps, omega_radps):
            self.firmware.stop()
            return
        self.firmware.set_vel(v_mps)
        self.firmware.set_rot_vel(omega_radps)

    async def set_wheels(self, left_mps: float, right_mps: float) -> None:
        self._require()
        if not finite_speeds("set_wheels", left_mps, right_mps):
            self.firmware.stop()
            return
        self.firmware.set_wheels(left_mps, right_mps)

    async def stop(self) -> None:
        self._require()
        self.firmware.stop()

    async def estop(self) -> None:
        self._require()
        self.firmware.estop()

    async def set_payload(self, payload_kg: float) -> None:
        rated = self.firmware.body.plant.model.max_payload_kg
        if not (math.isfinite(payload_kg) and 0 <= payload_kg <= rated):
            raise ValueError(f"payload_kg must be 0 to {rated:g} kg; got {payload_kg}")
        self.firmware._set_plant(payload_kg=payload_kg)

    def set_battery(self, battery_v: float) -> None:
        """Make the simulated battery read ``battery_v`` volts from the next report on."""
        self.firmware._set_plant(battery_v=battery_v)

    @property
    def payload_kg(self) -> float:
        """The load the simulated drive carries, in kg."""
        return float(self.firmware.body.plant.options.payload_kg)

    async def close(self) -> None:
        if self._task is not None:
            self.firmware.enable(False)
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._task
            self._task = None
        self._stream.close()


def open_robot(url: str, speed: float = 1.0, options: ClientOptions | None = None) -> Robot:
    """``sim`` (in process) or an ARCOS URL (``tcp://…``, ``serial://…``)."""
    if url in ("sim", "sim://"):
        return SimRobot(speed=speed)
    return ArcosRobot(url, options)


def _along(origin: Pose, pose: Pose) -> float:
    return (pose.x - origin.x) * math.cos(origin.theta) + (pose.y - origin.y) * math.sin(
        origin.theta
    )


async def drive_distance(
    robot: Robot,
    distance_m: float,
    speed_mps: float,
    decel_mps2: float = 0.3,
    decel_frac: float = 0.6,
    gain_per_s: float = 1.2,
    tolerance_m: float = 0.001,
) -> float:
    """Drive straight ``distance_m`` (negative: backwards) and stop on it; the odometric
    distance actually covered, measured once the robot is at rest.

    The stop is position-controlled (:func:`server.motion.approach_speed`): the robot brakes
    at ``decel_frac × decel_mps2`` before the target, then closes in proportionally.
    """
    origin = (await robot.next_observation()).pose
    budget = round((abs(distance_m) / max(speed_mps, 1e-3) + 15.0) / robot.cycle_s)
    still, obs = 0, None
    async for obs in robot.observations():
        err = distance_m - _along(origin, obs.pose)
        still = still + 1 if abs(obs.v_mps) < 0.004 else 0
        budget -= 1
        if (abs(err) < tolerance_m and still >= 3) or budget <= 0:
            break
        await robot.drive(approach_speed(err, speed_mps, decel_frac * decel_mps2, gain_per_s), 0.0)
    await robot.stop()
    if obs is None or budget <= 0:
        raise RobotLinkError(f"the robot did not reach {distance_m:+.3f} m in time")
    return _along(origin, obs.pose)


async def turn_by(
    robot: Robot,
    angle_rad: float,
    rate_radps: float,
    decel_radps2: float = math.radians(100.0),
    decel_frac: float = 0.6,
    gain_per_s: float = 1.2,
    tolerance_rad: float = math.radians(0.3),
) -> float:
    """Turn in place by ``angle_rad`` (counter-clockwise positive) and stop on it; the
    odometric turn actually made, once at rest (same control law as :func:`drive_distance`)."""
    start = (await robot.next_observation()).pose.theta
    budget = round((abs(angle_rad) / max(rate_radps, 1e-3) + 15.0) / robot.cycle_s)
    still, turned = 0, 0.0
    async for obs in robot.observations():
        turned = angle_diff(obs.pose.theta, start)
        if abs(angle_rad) > math.pi / 2 and turned * angle_rad < 0:
            turned += math.copysign(2 * math.pi, angle_rad)  # past ±π on the way round
        err = angle_rad - turned
        still = still + 1 if abs(obs.omega_radps) < math.radians(1.0) else 0
        budget -= 1
        if (abs(err) < tolerance_rad and still >= 3) or budget <= 0:
            break
        await robot.drive(
            0.0, approach_speed(err, rate_radps, decel_frac * decel_radps2, gain_per_s)
        )
    await robot.stop()
    if budget <= 0:
        raise RobotLinkError(f"the robot did not turn {math.degrees(angle_rad):+.1f}° in time")
    return turned
