"""Byte links to a robot: TCP (asyncio streams) and serial ports (pyserial + non-blocking fd).

URLs: ``tcp://host[:port]`` (default port 8101, MobileSim's) and
``serial:///dev/ttyUSB0?baud=9600`` (raw 8N1, no flow control, as ARIA opens it, §1).
Nothing here blocks the event loop: the serial fd is non-blocking and polled by the loop.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import socket
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal
from urllib.parse import parse_qs, urlsplit

from core.errors import RobotLinkError

DEFAULT_TCP_PORT = 8101
DEFAULT_BAUD = 9600


@dataclass(frozen=True, slots=True)
class RobotUrl:
    """A parsed robot address."""

    kind: Literal["tcp", "serial"]
    host: str = "127.0.0.1"
    port: int = DEFAULT_TCP_PORT
    device: str = ""
    baud: int = DEFAULT_BAUD

    def __str__(self) -> str:
        if self.kind == "tcp":
            return f"tcp://{self.host}:{self.port}"
        return f"serial://{self.device}?baud={self.baud}"


def parse_robot_url(url: str) -> RobotUrl:
    """Parse ``tcp://host:port`` or ``serial:///dev/…?baud=N``; a clear error otherwise."""
    hint = "use tcp://HOST:PORT (e.g. tcp://127.0.0.1:8101) or serial:///dev/ttyUSB0?baud=9600"
    parts = urlsplit(url)
    try:
        if parts.scheme == "tcp" and parts.hostname:
            return RobotUrl("tcp", host=parts.hostname, port=parts.port or DEFAULT_TCP_PORT)
        if parts.scheme == "serial" and parts.path:
            baud = int(parse_qs(parts.query).get("baud", [str(DEFAULT_BAUD)])[0])
            return RobotUrl("serial", device=parts.path, baud=baud)
    except ValueError as err:
        raise RobotLinkError(f"bad robot address {url!r} ({err}); {hint}") from None
    raise RobotLinkError(f"bad robot address {url!r}; {hint}")


class Link(ABC):
    """A bidirectional byte stream; ``read`` returns ``b""`` once the peer is gone."""

    kind: Literal["tcp", "serial"] = "tcp"

    @abstractmethod
    async def read(self) -> bytes:
        """The next bytes received (at least one), or ``b""`` at end of stream."""

    @abstractmethod
    def write(self, data: bytes) -> None:
        """Queue bytes for sending; raises :class:`RobotLinkError` once closed."""

    @abstractmethod
    async def close(self) -> None:
        """Close the link (idempotent)."""

    async def drain(self) -> None:  # noqa: B027 - nothing to wait for unless overridden
        """Wait until queued bytes have been handed to the OS."""

    async def set_baud(self, baud: int) -> None:  # noqa: B027 - TCP has no line speed
        """Change the line speed (serial links only)."""


class TcpLink(Link):
    """A TCP connection (either end) over asyncio streams."""

    kind: Literal["tcp", "serial"] = "tcp"

    def __init__(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        self._reader, self._writer = reader, writer
        sock = writer.get_extra_info("socket")
        if sock is not None:
            with contextlib.suppress(OSError):
                sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)

    async def read(self) -> bytes:
        try:
            return await self._reader.read(4096)
        except (ConnectionError, OSError):
            return b""

    def write(self, data: bytes) -> None:
        if self._writer.is_closing():
            raise RobotLinkError("the TCP link is closed")
        self._writer.write(data)

    async def drain(self) -> None:
        try:
            await self._writer.drain()
        except (ConnectionError, OSError) as err:
            raise RobotLinkError(f"the TCP link failed while sending: {err}") from err

    async def close(self) -> None:
        self._writer.close()
        with contextlib.suppress(ConnectionError, OSError):
            await self._writer.wait_closed()


class FdLink(Link):
    """A non-blocking file descriptor (a serial port, a pseudo-terminal) on the event loop.

    Args:
        fd: an open descriptor; made non-blocking here.
        on_close: releases the descriptor (closes the pyserial port, or ``os.close``).
        max_backlog: bytes kept while the peer is not reading; beyond it writes are dropped
            (a UART sends regardless), counted in ``dropped_bytes``.
    """

    kind: Literal["tcp", "serial"] = "serial"

    def __init__(
        self,
        fd: int,
        on_close: Callable[[], None] | None = None,
        max_backlog: int = 65536,
        baud_setter: Callable[[int], None] | None = None,
    ) -> None:
        os.set_blocking(fd, False)
        self.fd = fd
        self._loop = asyncio.get_running_loop()
        self._on_close = on_close
        self._baud_setter = baud_setter
        self._out = bytearray()
        self._max_backlog = max_backlog
        self._closed = False
        self.dropped_bytes = 0

    async def read(self) -> bytes:
        woken = False
        while not self._closed:
            try:
                data = os.read(self.fd, 4096)
            except BlockingIOError:
                data = None
            except OSError:
                return b""  # EIO: the device went away (or a pty lost its other end)
            if data:
                return data
            if data == b"" and woken:
                return b""  # readable yet empty: the line hung up
            woken = True
            ready: asyncio.Future[None] = self._loop.create_future()
            self._loop.add_reader(self.fd, _wake, ready)
            try:
                await ready
            finally:
                self._loop.remove_reader(self.fd)
        return b""

    def write(self, data: bytes) -> None:
        if self._closed:
            raise RobotLinkError("the serial link is closed")
        room = self._max_backlog - len(self._out)
        if room < len(data):
            self.dropped_bytes += len(data) - max(room, 0)
            data = data[: max(room, 0)]
        self._out += data
        self._flush()

    def _flush(self) -> None:
        if self._closed:
            return
        try:
            while self._out:
                n = os.write(self.fd, self._out)
                del self._out[:n]
        except BlockingIOError:
            pass
        except OSError:
            self.dropped_bytes += len(self._out)
            self._out.clear()
        self._loop.remove_writer(self.fd)
        if self._out:
            self._loop.add_writer(self.fd, self._flush)

    async def drain(self) -> None:
        while self._out and not self._closed:
            await asyncio.sleep(0.005)

    async def set_baud(self, baud: int) -> None:
        if self._baud_setter is not None:
            await self.drain()
            self._baud_setter(baud)

    async def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._loop.remove_reader(self.fd)
        self._loop.remove_writer(self.fd)
        if self._on_close is not None:
            with contextlib.suppress(OSError):
                self._on_close()


def _wake(ready: asyncio.Future[None]) -> None:
    if not ready.done():
        ready.set_result(None)


async def open_link(url: str | RobotUrl, timeout_s: float = 3.0) -> Link:
    """Open the link a robot URL names."""
    target = parse_robot_url(url) if isinstance(url, str) else url
    if target.kind == "tcp":
        try:
            reader, writer = await asyncio.wait_for(
                asyncio.open_connection(target.host, target.port), timeout_s
            )
        except (OSError, TimeoutError) as err:
            raise RobotLinkError(
                f"cannot connect to {target}: {err or 'timed out'}; is the robot or "
                "`carga sim-server` running there?"
            ) from err
        return TcpLink(reader, writer)
    return await _open_serial(target)


async def _open_serial(target: RobotUrl) -> Link:
    import serial  # pyserial; imported here so TCP users never need a serial stack

    def opener() -> serial.Serial:
        return serial.Serial(
            target.device,
            baudrate=target.baud,
            bytesize=serial.EIGHTBITS,
            parity=serial.PARITY_NONE,
            stopbits=serial.STOPBITS_ONE,
            xonxoff=False,
            rtscts=False,
            timeout=None,  # VMIN=1: with O_NONBLOCK an empty line reads EAGAIN, not b""
        )

    try:
        port = await asyncio.to_thread(opener)
    except (serial.SerialException, OSError, ValueError) as err:
        raise RobotLinkError(
            f"cannot open serial port {target.device}: {err}; check the device name and that "
            "you may use it (group dialout)"
        ) from err

    def set_baud(baud: int) -> None:
        port.baudrate = baud

    return FdLink(port.fileno(), on_close=port.close, baud_setter=set_baud)
