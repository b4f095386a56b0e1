"""The robot side of ARCOS, served the way MobileSim serves it, backed by ``SimFirmware``.

Server state machine (arcos-protocol.md §3.4): before OPEN, commands 0/1/2 without an argument
are SYNC0/1/2 and each gets its echo (SYNC2 with the robot's identity); command 1 with an
argument is OPEN and starts the SIP stream; after OPEN, 0 is PULSE and 2 is CLOSE. Unknown
commands are ignored. One client at a time; the next waits for the link. The simulation clock
runs whether or not anyone is connected, at ``speed`` × real time.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import time
from dataclasses import dataclass, field

from core.geometry import Pose
from server.arcos.commands import Cmd, Command, decode_command
from server.arcos.config import ArcosConfig, encode_config
from server.arcos.firmware import FirmwareReport, SimFirmware
from server.arcos.framing import Packet, StreamParser
from server.arcos.link import Link, TcpLink
from server.arcos.packets import MOBILESIM_P3DX, EncoderCounts, Identity, IoState, SimPose
from server.arcos.params import P3DX_PARAMS, ArcosParams
from server.arcos.sip import FLAG_ESTOP, FLAG_MOTORS_ENABLED, FLAG_SONAR_ENABLED, Sip, encode_sip

log = logging.getLogger("carga.sim")


@dataclass(frozen=True, slots=True)
class SimServerOptions:
    """How the simulator presents itself.

    Args:
        identity: the SYNC2 reply (MobileSim's P3-DX by default).
        params: conversion factors SIPs are encoded with (must match ``identity.subtype``).
        speed: simulated seconds per real second.
        watchdog_s: real seconds without any command after which the robot stops.
        allow_exit: obey SIM_EXIT (end the server); off by default, since any TCP client
            could otherwise stop the simulator for everyone.
        client_timeout_s: real seconds without a command after which the client is dropped,
            so a silent one does not hold the only session (ARIA's client gives up after 8 s
            without a packet; its keep-alive comes every 0.5 s).
    """

    identity: Identity = MOBILESIM_P3DX
    params: ArcosParams = P3DX_PARAMS
    speed: float = 1.0
    watchdog_s: float = 2.0
    allow_exit: bool = False
    client_timeout_s: float = 8.0
    config: ArcosConfig | None = field(default=None)


def sim_config(fw: SimFirmware, o: SimServerOptions) -> ArcosConfig:
    """A CONFIG reply describing the simulated robot (Top fields filled: zeros would freeze
    an ARIA client, §9.11)."""
    plant, m = fw.body.plant.options, fw.body.plant.model
    v_top, w_top = round(m.max_speed_mps * 1000), round(math.degrees(m.max_rot_speed_radps))
    return ArcosConfig(
        robot_type=o.identity.type,
        subtype=o.identity.subtype,
        serial_number="SIM",
        rot_vel_top=w_top,
        trans_vel_top=v_top,
        rot_accel_top=round(math.degrees(plant.rot_accel_radps2)),
        trans_accel_top=round(plant.accel_mps2 * 1000),
        pwm_max=1000,
        name=o.identity.name,
        sip_cycle_ms=round(plant.cycle_s * 1000),
        front_sonar=1,
        rear_sonar=1,
        low_battery_dv=115,
        watchdog_ms=round(o.watchdog_s * 1000),
        rot_vel_max=w_top,
        trans_vel_max=v_top,
        rot_accel=round(math.degrees(plant.rot_accel_radps2)),
        rot_decel=round(math.degrees(plant.rot_decel_radps2)),
        trans_accel=round(plant.accel_mps2 * 1000),
        trans_decel=round(plant.decel_mps2 * 1000),
        sonar_cycle_ms=40,
        ticks_mm=round(fw.options.ticks_per_mm),
        shutdown_dv=105,
        firmware_version="carga-sim",
    )


def sip_from_report(r: FirmwareReport, p: ArcosParams) -> Sip:
    """Encode one cycle in SIP units (x/y wrap at 15 bits, θ at ±π, §7.1)."""
    obs = r.obs
    flags = (FLAG_MOTORS_ENABLED if r.motors_enabled else 0) | (FLAG_ESTOP if r.estop else 0)
    flags |= FLAG_SONAR_ENABLED if r.sonar_enabled else 0
    stall = 0x0101 if obs.stalled else 0
    battery_dv = round(obs.battery_v * 10)
    return Sip(
        x=p.dist_units(obs.pose.x),
        y=p.dist_units(obs.pose.y),
        th=p.angle_units(obs.pose.theta),
        left_vel=p.vel_units(obs.left_mps),
        right_vel=p.vel_units(obs.right_mps),
        battery=max(0, min(255, battery_dv)),
        stall_bumpers=stall,
        control=p.angle_units(r.heading_goal_rad),
        flags=flags,
        compass=round(math.degrees(r.true_pose.theta) % 360 / 2) % 180,
        sonars=tuple((i, p.range_units(rng)) for i, rng in r.sonars),
        moving=r.moving,
        analog_port=0,
        analog=0,
        digin=0,
        digout=0,
        battery_dv=battery_dv,
        charge_state=0,
        rot_vel_x10=round(math.degrees(obs.omega_radps) * 10),
    )


class _Session:
    """One client on one link."""

    def __init__(self, server: SimServer, link: Link) -> None:
        self.server, self.link = server, link
        self.parser = StreamParser()
        self.open = False
        self.last_command = time.monotonic()
        self.encoder_stream = False
        self.io_requests = 0  # 0 none, 1 one packet, 2 continuous

    def send(self, data: bytes) -> None:
        with contextlib.suppress(Exception):
            self.link.write(data)

    async def _read(self) -> bytes:
        """The next bytes, or ``b""`` when the client has sent no command for too long."""
        timeout_s = self.server.options.client_timeout_s
        while True:
            left_s = timeout_s - (time.monotonic() - self.last_command)
            if left_s <= 0:
                log.warning("client silent for %.1f s: dropped", timeout_s)
                return b""
            try:
                return await asyncio.wait_for(self.link.read(), left_s)
            except TimeoutError:
                continue

    async def run(self) -> None:
        try:
            while data := await self._read():
                for packet in self.parser.feed(data):
                    try:
                        self.handle(packet)
                    except Exception:  # one odd command must not end the session
                        log.exception("command %d failed", packet.id)
        finally:
            if self.open:
                self.server.firmware.enable(False)

    def on_cycle(self, report: FirmwareReport) -> None:
        if not self.open:
            return
        fw = self.server.firmware
        if time.monotonic() - self.last_command > self.server.options.watchdog_s:
            fw.stop()  # ARCOS's watchdog: no command for too long, stop (stay open)
        self.send(encode_sip(sip_from_report(report, self.server.options.params)))
        if self.encoder_stream:
            self.send(EncoderCounts(*report.encoder_ticks).encode())
        if self.io_requests:
            self.send(IoState((0,), (0,), (0,) * 8).encode())
            self.io_requests = 2 if self.io_requests == 2 else 0

    def handle(self, packet: Packet) -> None:
        self.last_command = time.monotonic()
        cmd = decode_command(packet)
        n, arg = cmd.number, cmd.int_arg
        if n in (Cmd.SYNC0, Cmd.SYNC1, Cmd.SYNC2):
            self._sync_or_session(cmd)
        elif not self.open:
            return  # ARCOS ignores everything else until OPEN
        elif n == Cmd.SIM_SET_POSE:
            pose = SimPose.decode(packet)
            if pose is not None:
                x, y = pose.x_mm / 1000.0, pose.y_mm / 1000.0
                self.server.firmware.set_true_pose(Pose(x, y, math.radians(pose.th_deg)))
        else:
            self._command(cmd, n, arg)

    def _sync_or_session(self, cmd: Command) -> None:
        fw, n = self.server.firmware, cmd.number
        if n == Cmd.OPEN and cmd.arg is not None:
            self.open = True
            log.info("client opened the session")
        elif n == Cmd.CLOSE and self.open:
            self.open = False
            fw.enable(False)
            log.info("client closed the session")
        elif not self.open and cmd.arg is None:
            reply = self.server.options.identity.encode() if n == 2 else Packet(n).encode()
            self.send(reply)
        # OPEN + PULSE (cmd 0) only feeds the watchdog

    def _command(self, cmd: Command, n: int, arg: int | None) -> None:
        fw, a = self.server.firmware, arg or 0
        p = self.server.options.params
        if n == Cmd.ENABLE:
            fw.enable(bool(a))
        elif n == Cmd.VEL:
            fw.set_vel(a / 1000.0)
        elif n in (Cmd.RVEL, Cmd.ROTATE):
            fw.set_rot_vel(math.radians(a))
        elif n == Cmd.VEL2:
            left, right = cmd.vel2_units()
            fw.set_wheels(p.vel2_mps(left), p.vel2_mps(right))
        elif n == Cmd.MOVE:
            fw.move(a / 1000.0)
        elif n == Cmd.HEAD:
            fw.head(math.radians(a))
        elif n == Cmd.DHEAD:
            fw.head(fw.odom_pose.theta + math.radians(a))
        elif n == Cmd.STOP:
            fw.stop()
        elif n == Cmd.ESTOP:
            fw.estop()
        elif n == Cmd.SETV:
            fw.set_max_vel(a / 1000.0)
        elif n == Cmd.SETRV:
            fw.set_max_rot_vel(math.radians(a))
        elif n == Cmd.SETA:
            fw.set_accel(a / 1000.0)
        elif n == Cmd.SETRA:
            fw.set_rot_accel(math.radians(a))
        elif n == Cmd.SONAR:
            fw.sonar_enabled = bool(a)
        elif n == Cmd.CONFIG:
            self.send(encode_config(self.server.config))
        elif n == Cmd.ENCODER:
            self.encoder_stream = a > 0
        elif n == Cmd.IOREQUEST:
            self.io_requests = max(0, min(2, a))
        elif n == Cmd.SIM_RESET:
            fw.reset()
        elif n == Cmd.SIM_MESSAGE:
            log.info("client says: %s", cmd.text())
        elif n == Cmd.SIM_EXIT:
            if self.server.options.allow_exit:
                self.server.request_exit(a)
            else:
                log.warning("SIM_EXIT ignored (start the server with --allow-sim-exit)")
        # anything else (BATTERYINFO, SOUNDTOG, the sim-laser set-up 31/35-38, …) is ignored


class SimServer:
    """Serves one :class:`SimFirmware` to one client at a time.

    Args:
        firmware: the simulated robot's firmware.
        options: identity, factors, speed, watchdog.
    """

    def __init__(self, firmware: SimFirmware, options: SimServerOptions | None = None) -> None:
        self.firmware = firmware
        self.options = options or SimServerOptions()
        if self.options.speed <= 0 or not math.isfinite(self.options.speed):
            raise ValueError(f"speed must be a positive number; got {self.options.speed}")
        self.config = self.options.config or sim_config(firmware, self.options)
        self.last_report: FirmwareReport | None = None
        self.exit_code: int | None = None
        self.exited = asyncio.Event()
        self.sessions_served = 0
        self._session: _Session | None = None
        self._turn = asyncio.Lock()
        self._clock: asyncio.Task[None] | None = None
        self._links: set[Link] = set()

    def start(self) -> None:
        """Start the simulation clock (idempotent)."""
        if self._clock is None:
            self._clock = asyncio.create_task(self._run_clock())

    async def _run_clock(self) -> None:
        period = self.firmware.body.plant.options.cycle_s / self.options.speed
        next_t = time.monotonic()
        while True:
            report = self.firmware.step()
            self.last_report = report
            if self._session is not None:
                self._session.on_cycle(report)
            next_t += period
            delay = next_t - time.monotonic()
            if delay < -5 * period:  # fell far behind (a slow machine): do not race to catch up
                next_t, delay = time.monotonic(), 0.0
            await asyncio.sleep(max(delay, 0.0))

    async def serve_link(self, link: Link) -> None:
        """Serve one client on ``link`` until it goes away (waits for its turn)."""
        self.start()
        async with self._turn:
            session = _Session(self, link)
            self._session = session
            self.sessions_served += 1
            try:
                await session.run()
            finally:
                self._session = None
                await link.close()

    async def serve_tcp(self, host: str = "127.0.0.1", port: int = 8101) -> asyncio.Server:
        """Listen on TCP; returns the server (``port=0`` picks a free port)."""
        self.start()

        async def on_client(r: asyncio.StreamReader, w: asyncio.StreamWriter) -> None:
            log.info("client connected from %s", w.get_extra_info("peername"))
            link = TcpLink(r, w)
            self._links.add(link)
            try:
                await self.serve_link(link)
            finally:
                self._links.discard(link)

        return await asyncio.start_server(on_client, host, port)

    def request_exit(self, code: int) -> None:
        """SIM_EXIT: record the code and signal :attr:`exited`."""
        self.exit_code = code
        self.exited.set()

    async def close(self) -> None:
        """Hang up on every client (they see end of stream) and stop the clock."""
        for link in list(self._links):
            await link.close()
        for _ in range(100):  # let the sessions see their end of stream and finish
            if not self._links:
                break
            await asyncio.sleep(0.01)
        if self._clock is not None:
            self._clock.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._clock
            self._clock = None
