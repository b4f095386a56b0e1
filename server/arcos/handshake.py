"""The client side of connecting, step by step as ARIA does it (arcos-protocol.md §3.1).

SYNC0/1/2 with ARIA's retry rules, then OPEN, the optional CONFIG request with its timeout,
and the commands ARIA sends once connected (BATTERYINFO, SETV/SETRV and the accelerations).
"""

from __future__ import annotations

import asyncio
import logging
import time
from dataclasses import dataclass

from core.errors import RobotLinkError
from server.arcos.commands import Cmd, encode_command
from server.arcos.config import ArcosConfig, decode_config
from server.arcos.framing import Packet
from server.arcos.link import Link
from server.arcos.packets import CONFIG_ID, RESET_IDS, Identity
from server.arcos.sip import is_sip

log = logging.getLogger("carga.arcos")

#: Bauds ARIA sends CLOSE at on its 2nd silent SYNC over serial (§3.1 step 2).
CLOSE_BAUDS = (9600, 38400, 115200, 19200, 57600)


@dataclass(frozen=True, slots=True)
class SyncOptions:
    """Retry rules of the SYNC exchange and the CONFIG wait.

    Args:
        reply_timeout_s: wait for each SYNC reply (ARIA: 1000 ms).
        max_silent: give up after more than this many silent waits (ARIA: 5).
        max_tries: give up after this many SYNCs in all (ARIA: 50).
        config_timeout_s: wait for CONFIG after OPEN (ARIA: 1000 ms).
        config_resend_s: re-request CONFIG this often while waiting (ARIA: ≥ 200 ms).
        cycle_s: ARIA's task cycle, used for its pauses.
    """

    reply_timeout_s: float = 1.0
    max_silent: int = 5
    max_tries: int = 50
    config_timeout_s: float = 1.0
    config_resend_s: float = 0.2
    cycle_s: float = 0.1


#: Put in the receive queue by the reader when the link ends during the handshake.
LINK_CLOSED = Packet(-1)


async def _recv(rx: asyncio.Queue[Packet], timeout_s: float) -> Packet | None:
    try:
        pkt = await asyncio.wait_for(rx.get(), max(timeout_s, 0.0))
    except TimeoutError:
        return None
    if pkt is LINK_CLOSED:
        raise RobotLinkError("the robot closed the link during the connect handshake")
    return pkt


async def _discard(rx: asyncio.Queue[Packet], for_s: float) -> list[Packet]:
    """Collect (and drop) what arrives for ``for_s``."""
    end, got = time.monotonic() + for_s, []
    while (pkt := await _recv(rx, end - time.monotonic())) is not None:
        got.append(pkt)
    return got


async def sync(link: Link, rx: asyncio.Queue[Packet], opts: SyncOptions, baud: int) -> Identity:
    """Run SYNC0, SYNC1, SYNC2 until the robot names itself; raises RobotLinkError."""
    if link.kind == "serial":
        link.write(b"WMS2\r")  # ARIA's radio-modem preamble, serial only
    await _discard(rx, 2 * opts.cycle_s)
    step, tries, silent = 0, 0, 0
    while True:
        tries += 1
        if tries > opts.max_tries:
            raise RobotLinkError(f"no SYNC handshake after {opts.max_tries} tries")
        link.write(encode_command(step))
        reply = await _recv(rx, opts.reply_timeout_s)
        if reply is None:
            silent += 1
            log.debug("SYNC%d: no reply (%d silent)", step, silent)
            if silent > opts.max_silent:
                raise RobotLinkError(
                    f"the robot did not answer SYNC{step} ({silent} waits of "
                    f"{opts.reply_timeout_s:g} s); is it switched on and is this the right port?"
                )
            if silent == 2 and link.kind == "serial":
                for b in CLOSE_BAUDS:  # a robot left at another baud by an earlier session
                    await link.set_baud(b)
                    link.write(encode_command(Cmd.CLOSE, 1))
                    await link.drain()
                await link.set_baud(baud)
            if silent >= 4:
                link.write(encode_command(Cmd.OPEN, 1))  # dislodge a robot synced, never opened
            continue
        if reply.id == step:
            if step == 2:
                return Identity.decode(reply)
            step += 1
        elif is_sip(reply.id):
            # still open from an earlier session: close it, and again for each further SIP
            link.write(encode_command(Cmd.CLOSE, 1))
            for pkt in await _discard(rx, 2 * opts.cycle_s):
                if is_sip(pkt.id):
                    link.write(encode_command(Cmd.CLOSE, 1))
            step = 0
        elif reply.id in RESET_IDS:
            await _discard(rx, 2 * opts.cycle_s)
            step = 0
        else:
            step = 0


async def request_config(
    link: Link, rx: asyncio.Queue[Packet], opts: SyncOptions
) -> ArcosConfig | None:
    """Ask for CONFIG until it comes or the timeout passes (``None``: the robot sent none)."""
    end = time.monotonic() + opts.config_timeout_s
    while (left := end - time.monotonic()) > 0:
        link.write(encode_command(Cmd.CONFIG, 1))
        resend_at = time.monotonic() + min(opts.config_resend_s, left)
        while (pkt := await _recv(rx, resend_at - time.monotonic())) is not None:
            if pkt.id == CONFIG_ID:
                return decode_config(pkt)
    return None


def connect_commands(config: ArcosConfig | None) -> list[bytes]:
    """What ARIA sends once connected: BATTERYINFO 1, then SETV/SETRV and the non-zero
    accelerations of its working limits (from CONFIG, else its 2200 mm/s and 500 °/s)."""
    out = [encode_command(Cmd.BATTERYINFO, 1)]
    if config is None:
        return [*out, encode_command(Cmd.SETV, 2200), encode_command(Cmd.SETRV, 500)]
    c = config

    def cmd(number: int, value: int) -> bytes:
        return encode_command(number, max(-32767, min(32767, value)))

    out.append(cmd(Cmd.SETV, c.trans_vel_max or c.trans_vel_top))
    out += [cmd(Cmd.SETA, a) for a in (c.trans_accel, -c.trans_decel) if a]
    out.append(cmd(Cmd.SETRV, c.rot_vel_max or c.rot_vel_top))
    out += [cmd(Cmd.SETRA, a) for a in (c.rot_accel, -c.rot_decel) if a]
    return out
