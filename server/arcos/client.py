"""``ArcosClient``: an asyncio driver for an ARCOS robot (P3-DX on serial, MobileSim on TCP).

One connection at a time: the ARIA connect sequence (``handshake``), a reader task that turns
SIPs into :class:`RobotState` (never raising out of its loop), and a ticker that sends the
keep-alive (the motion command again, or PULSE) and declares the link lost when no SIP has come
for ``loss_timeout_s``. On any fault the robot is told to stop first, motion commands stop at
once and a ``lost`` :class:`LinkEvent` says so; with ``reconnect`` it then retries with back-off.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import time
from collections.abc import AsyncIterator
from dataclasses import dataclass, field
from typing import Literal

from core.errors import RobotLinkError
from core.geometry import Pose
from core.robot import body_to_wheels
from server.arcos.commands import Cmd, encode_command, encode_vel2
from server.arcos.config import ArcosConfig, decode_config
from server.arcos.framing import Packet, StreamParser
from server.arcos.handshake import (
    LINK_CLOSED,
    SyncOptions,
    connect_commands,
    request_config,
    sync,
)
from server.arcos.link import Link, RobotUrl, open_link, parse_robot_url
from server.arcos.odometry import OdometryTracker
from server.arcos.packets import CONFIG_ID, ENCODER_ID, RESET_IDS, EncoderCounts, Identity, SimPose
from server.arcos.params import P3DX_PARAMS, ArcosParams, deg, mm, params_for
from server.arcos.sip import Sip, decode_sip, is_sip
from server.arcos.state import LinkEvent, LinkEventKind, RobotState, SonarReading, state_from_sip
from server.broadcast import Broadcast

log = logging.getLogger("carga.arcos")
Motion = tuple[Literal["vel", "vel2"], int, int]


def finite_speeds(what: str, *speeds: float) -> bool:
    """True if every speed is finite; else log what came in (the caller then stops the robot).

    ``max(-v_max, min(v_max, nan))`` is ``v_max``: an unchecked NaN would drive at full speed.
    """
    if all(math.isfinite(v) for v in speeds):
        return True
    log.error("%s%s: a speed is not finite; sending STOP instead", what, tuple(speeds))
    return False


@dataclass(frozen=True, slots=True)
class ClientOptions:
    """How the client talks to the robot.

    Args:
        sync: SYNC/CONFIG retry rules.
        request_config: ask for CONFIG after OPEN.
        require_config: fail the connection when no CONFIG comes.
        keepalive_s: longest silence towards the robot (ARIA: 500 ms).
        loss_timeout_s: no SIP for this long means the link is lost (ARIA: 8 s).
        tick_s: period of the keep-alive/loss check.
        reconnect: after a loss, reconnect with exponential back-off.
        backoff_initial_s: first reconnect delay.
        backoff_max_s: longest reconnect delay.
        command_mode: ``"vel_rvel"`` (VEL + RVEL, 1 mm/s and 1 °/s) or ``"vel2"`` (per wheel).
        params: conversion factors; ``None`` picks them from the SYNC2 subtype.
        open_timeout_s: TCP connect / serial open timeout.
        close_linger_s: pause after CLOSE before the port closes (ARIA: 1 s).
    """

    sync: SyncOptions = field(default_factory=SyncOptions)
    request_config: bool = True
    require_config: bool = False
    keepalive_s: float = 0.4
    loss_timeout_s: float = 1.0
    tick_s: float = 0.05
    reconnect: bool = False
    backoff_initial_s: float = 0.25
    backoff_max_s: float = 4.0
    command_mode: Literal["vel_rvel", "vel2"] = "vel_rvel"
    params: ArcosParams | None = None
    open_timeout_s: float = 3.0
    close_linger_s: float = 0.1


class ArcosClient:
    """Drive one ARCOS robot at ``url`` (``tcp://host:port`` or ``serial:///dev/…?baud=N``)."""

    def __init__(self, url: str | RobotUrl, options: ClientOptions | None = None) -> None:
        self.url = parse_robot_url(url) if isinstance(url, str) else url
        self.options = options or ClientOptions()
        self.identity: Identity | None = None
        self.config: ArcosConfig | None = None
        self.params: ArcosParams = self.options.params or P3DX_PARAMS
        self.encoder: EncoderCounts | None = None
        self.parser = StreamParser()
        self.states: Broadcast[RobotState] = Broadcast()
        self.events: Broadcast[LinkEvent] = Broadcast()
        self.last_event: LinkEvent | None = None
        self.dispatch_errors = 0
        self._phase: Literal["idle", "sync", "open", "lost", "closed"] = "idle"
        self._link: Link | None = None
        self._rx: asyncio.Queue[Packet] = asyncio.Queue(256)
        self._tracker = OdometryTracker(self.params)
        self._sonars: dict[int, SonarReading] = {}
        self._seq = 0
        self._motion: Motion | None = None
        self._sent: Motion | None = None
        self._last_sip = self._last_tx = 0.0
        self._tasks: set[asyncio.Task[None]] = set()
        self._reader: asyncio.Task[None] | None = None
        self._ticker: asyncio.Task[None] | None = None
        self._reconnecting = False
        self._lost_reason = ""
        #: ENABLE / SONAR as last asked, sent again after a reconnect (motion is not restored)
        self._restore: dict[int, int] = {}

    # ----------------------------------------------------------------- state
    @property
    def connected(self) -> bool:
        """The session is open and SIPs are arriving."""
        return self._phase == "open"

    @property
    def link_detail(self) -> str:
        """Why the link is in its phase, for messages: the reason of the loss, if lost."""
        if self._phase in ("lost", "sync") and self._lost_reason:
            again = "; reconnecting by itself" if self._reconnecting else ""
            return f"the robot link is lost ({self._lost_reason}){again}"
        detail = f" ({self.last_event.detail})" if self.last_event else ""
        return f"the robot link is {self._phase}{detail}"

    @property
    def state(self) -> RobotState | None:
        """The latest state (``None`` before the first SIP)."""
        return self.states.latest

    def subscribe(self) -> AsyncIterator[RobotState]:
        """Every state from now on."""
        return self.states.subscribe()

    async def next_state(self, timeout_s: float | None = None) -> RobotState:
        """The next SIP's state; :class:`RobotLinkError` if none comes in time."""
        timeout = self.options.loss_timeout_s if timeout_s is None else timeout_s
        try:
            return await self.states.next(timeout)
        except TimeoutError:
            raise RobotLinkError(f"no robot state within {timeout:g} s") from None

    # ------------------------------------------------------------- lifecycle
    async def connect(self) -> Identity:
        """Open the link and run ARIA's connect sequence; raises :class:`RobotLinkError`."""
        if self._phase == "closed":
            raise RobotLinkError("this client was closed; make a new ArcosClient")
        if self._reconnecting:
            raise RobotLinkError(f"cannot connect now: {self.link_detail}")
        if self._phase != "open":
            await self._open_session()
            self._emit("connected", f"{self.identity} on {self.url}")
        if self._ticker is None:
            self._ticker = asyncio.create_task(self._tick_loop())
        assert self.identity is not None
        return self.identity

    async def _open_session(self) -> None:
        o = self.options
        link = await open_link(self.url, o.open_timeout_s)
        self._link, self._phase = link, "sync"
        self._rx = asyncio.Queue(256)
        self._reader = asyncio.create_task(self._read_loop(link))
        try:
            self.identity = await sync(link, self._rx, o.sync, self.url.baud)
            self.params = o.params or params_for(self.identity.subtype, self.identity.name)
            self._tracker.rebase(self.params)
            self._sonars.clear()
            self._seq = 0
            await asyncio.sleep(o.sync.cycle_s)
            self._last_sip = time.monotonic()
            self._phase = "open"
            self._write(encode_command(Cmd.OPEN, 1))
            if o.request_config:
                self.config = await request_config(link, self._rx, o.sync) or self.config
                if self.config is None and o.require_config:
                    raise RobotLinkError("the robot sent no CONFIG packet (require_config is on)")
            for packet in connect_commands(self.config if o.request_config else None):
                self._write(packet)
            await self.next_state(max(o.loss_timeout_s, 2 * o.sync.reply_timeout_s))
        except BaseException:
            if self._phase != "closed":
                self._phase = "lost"
            await self._drop_link()
            raise

    async def close(self) -> None:
        """Motors off, CLOSE, close the port (ARIA's disconnect); idempotent."""
        if self._phase == "closed":
            return
        was_open = self._phase == "open"
        self._phase, self._motion = "closed", None
        for task in (self._ticker, *self._tasks):
            if task is not None and task is not asyncio.current_task():
                task.cancel()
        if was_open and self._link is not None:
            with contextlib.suppress(RobotLinkError):
                self._link.write(encode_command(Cmd.ENABLE, 0))
                await asyncio.sleep(self.options.sync.cycle_s)
                self._link.write(encode_command(Cmd.CLOSE, 1))
                await asyncio.wait_for(self._link.drain(), 1.0)
                await asyncio.sleep(self.options.close_linger_s)
        await self._drop_link()
        self._emit("closed", "disconnected on request")
        self.states.close()
        self.events.close()

    async def _drop_link(self) -> None:
        reader, link = self._reader, self._link
        self._reader = self._link = None
        if reader is not None and reader is not asyncio.current_task():
            reader.cancel()
        if link is not None:
            with contextlib.suppress(Exception):
                await asyncio.wait_for(link.close(), 1.0)

    def _emit(self, kind: LinkEventKind, detail: str) -> None:
        event = LinkEvent(kind, time.monotonic(), detail)
        self.last_event = event
        (log.warning if kind in ("lost", "reconnecting") else log.info)("link %s: %s", kind, detail)
        self.events.publish(event)

    def _spawn(self, coro: object) -> None:
        task = asyncio.ensure_future(coro)  # type: ignore[call-overload]
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)

    def _fault(self, reason: str) -> None:
        """Stop first, stop sending motion, say so; then drop the link (and reconnect)."""
        if self._phase == "sync":  # the handshake is waiting: make it fail now
            with contextlib.suppress(asyncio.QueueFull):
                self._rx.put_nowait(LINK_CLOSED)
            return
        if self._phase != "open":
            return
        self._phase, self._motion, self._sent = "lost", None, None
        self._lost_reason = reason
        self._reconnecting = self.options.reconnect  # now, so connect() is refused meanwhile
        if self._link is not None:
            with contextlib.suppress(Exception):
                self._link.write(
                    encode_command(Cmd.STOP)
                    + encode_command(Cmd.VEL, 0)
                    + encode_command(Cmd.RVEL, 0)
                )
        self._emit("lost", f"{reason}; STOP sent and motion commands stopped")
        self._spawn(self._after_fault())

    async def _after_fault(self) -> None:
        await self._drop_link()
        if not self.options.reconnect:
            return
        try:
            await self._reconnect()
        finally:
            self._reconnecting = False

    async def _reconnect(self) -> None:
        """Retry the session with exponential back-off until it opens or the client closes."""
        delay, attempt = self.options.backoff_initial_s, 0
        while self._phase == "lost":
            attempt += 1
            self._emit("reconnecting", f"attempt {attempt} in {delay:.2f} s")
            await asyncio.sleep(delay)
            try:
                await self._open_session()
                for number, arg in self._restore.items():
                    self._write(encode_command(number, arg))
            except Exception as err:  # any failure is one more attempt, never the loop's end
                log.info("reconnect attempt %d failed: %s", attempt, err)
                if self._phase == "open":
                    self._fault(f"reconnect attempt {attempt} failed after opening: {err}")
                    return
                delay = min(2 * delay, self.options.backoff_max_s)
                continue
            self._emit("reconnected", f"{self.identity} on {self.url}; motion stays stopped")

    # --------------------------------------------------------------- reading
    async def _read_loop(self, link: Link) -> None:
        while True:
            try:
                data = await asyncio.wait_for(link.read(), 0.1)
            except TimeoutError:
                # ARIA drops a partial packet after 100 ms without a byte
                packets = self.parser.expire() if self.parser.pending else []
            else:
                if not data:
                    self._fault("the robot closed the link (end of stream)")
                    return
                packets = self.parser.feed(data)
            for packet in packets:
                try:
                    self._dispatch(packet)
                except Exception:  # a bug in one packet's handling must not end the loop
                    self.dispatch_errors += 1
                    log.exception("could not handle packet 0x%02X", packet.id)

    def _dispatch(self, packet: Packet) -> None:
        if self._phase == "open" and is_sip(packet.id):
            self._on_sip(decode_sip(packet))
            return
        if packet.id in RESET_IDS and self._phase == "open":
            self._fault(f"the robot reset (packet 0x{packet.id:02X})")
            return
        if packet.id == CONFIG_ID:
            self.config = decode_config(packet)
        elif packet.id == ENCODER_ID:
            self.encoder = EncoderCounts.decode(packet)
        if not self._rx.full():
            self._rx.put_nowait(packet)

    def _on_sip(self, sip: Sip) -> None:
        now = time.monotonic()
        self._last_sip = now
        self._seq += 1
        pose = self._tracker.update(sip.x, sip.y, sip.th)
        state = state_from_sip(
            sip, self.params, pose, self._tracker.encoder_pose, self._sonars, self._seq, now
        )
        self.states.publish(state)

    # ------------------------------------------------------------- ticking
    async def _tick_loop(self) -> None:
        o = self.options
        while self._phase != "closed":
            await asyncio.sleep(o.tick_s)
            if self._phase != "open":
                continue
            now = time.monotonic()
            if now - self._last_sip > o.loss_timeout_s:
                self._fault(f"no SIP for {now - self._last_sip:.2f} s")
            elif now - self._last_tx >= o.keepalive_s:
                with contextlib.suppress(RobotLinkError):
                    self._send_motion(resend=True)

    # --------------------------------------------------------------- sending
    def _write(self, data: bytes) -> None:
        if self._link is None:
            raise RobotLinkError("not connected to the robot")
        self._link.write(data)
        self._last_tx = time.monotonic()

    def _require_open(self, what: str) -> None:
        if self._phase != "open":
            raise RobotLinkError(f"cannot {what}: {self.link_detail}")

    def _send_motion(self, resend: bool = False) -> None:
        m, s = self._motion, self._sent
        if m is None:
            self._write(encode_command(Cmd.PULSE))
            return
        kind, a, b = m
        if kind == "vel2":
            if resend or m != s:
                self._write(encode_vel2(a, b))
        else:
            changed_kind = s is None or s[0] != "vel"
            if resend or changed_kind or s is None or s[1] != a:
                self._write(encode_command(Cmd.VEL, a))
            if resend or changed_kind or s is None or s[2] != b:
                self._write(encode_command(Cmd.RVEL, b))
        self._sent = m

    async def send(self, number: int, arg: int | None = None) -> None:
        """Send any command (protocol units); for what the named methods do not cover."""
        self._require_open(f"send command {number}")
        self._write(encode_command(number, arg))

    async def enable_motors(self, on: bool = True) -> None:
        """ENABLE 1 / 0 (sent again after a reconnect)."""
        await self.send(Cmd.ENABLE, int(on))
        self._restore[Cmd.ENABLE] = int(on)

    async def sonar(self, on: bool = True) -> None:
        """SONAR 1 / 0 (sent again after a reconnect)."""
        await self.send(Cmd.SONAR, int(on))
        self._restore[Cmd.SONAR] = int(on)

    def _limits(self) -> tuple[float, float]:
        c, p = self.config, self.params
        if c is not None and c.trans_vel_top and c.rot_vel_top:
            return c.trans_vel_top / 1000.0, math.radians(c.rot_vel_top)
        return p.max_vel_mps, p.max_rot_vel_radps

    async def drive(self, v_mps: float, omega_radps: float) -> None:
        """Body velocity: VEL + RVEL (or VEL2 in ``vel2`` mode), kept alive until changed.

        A NaN or infinite speed is a bug upstream, never a speed: it becomes a STOP, logged.
        """
        self._require_open("drive")
        if not finite_speeds("drive", v_mps, omega_radps):
            await self.stop()
            return
        v_max, w_max = self._limits()
        v = max(-v_max, min(v_max, v_mps))
        w = max(-w_max, min(w_max, omega_radps))
        if self.options.command_mode == "vel2":
            await self.set_wheels(*body_to_wheels(v, w, self.params.track_m))
            return
        self._motion = ("vel", mm(v), deg(w))
        self._send_motion()

    async def set_wheels(self, left_mps: float, right_mps: float) -> None:
        """Per-wheel speeds with VEL2 (20 mm/s steps on a P3-DX); NaN/inf become a STOP."""
        self._require_open("set wheel speeds")
        if not finite_speeds("set_wheels", left_mps, right_mps):
            await self.stop()
            return
        p = self.params
        self._motion = ("vel2", p.vel2_units(left_mps), p.vel2_units(right_mps))
        self._send_motion()

    async def move(self, distance_m: float) -> None:
        """MOVE: the firmware drives a relative distance (then holds still)."""
        self._require_open("move")
        self._motion = self._sent = None
        self._write(encode_command(Cmd.MOVE, mm(distance_m)))

    async def stop(self) -> None:
        """Zero velocity (VEL 0 + RVEL 0, as ARIA's stop), decelerating at the limits."""
        self._require_open("stop")
        self._motion = ("vel", 0, 0)
        self._send_motion(resend=True)

    async def sim_set_pose(self, pose: Pose) -> None:
        """SIM_SET_POSE: move the simulated robot (its true pose; odometry unchanged)."""
        self._require_open("set the simulator pose")
        self._write(SimPose(mm(pose.x), mm(pose.y), deg(pose.theta)).encode())

    async def estop(self) -> None:
        """ESTOP: stop at once, overriding the deceleration limit; then hold zero velocity."""
        self._require_open("e-stop")
        self._write(encode_command(Cmd.ESTOP))
        self._motion = ("vel", 0, 0)
        self._send_motion(resend=True)
