"""A TCP man-in-the-middle on 127.0.0.1 for fault tests: records what the client sends and can
freeze, kill, delay, dribble or corrupt what the server sends back."""

import asyncio
import contextlib
import random
import time
from dataclasses import dataclass, field

from server.arcos.commands import Command, decode_command
from server.arcos.framing import StreamParser


@dataclass
class Proxy:
    upstream_port: int
    frozen: bool = False
    delay_s: float = 0.0
    dribble: bool = False
    garbage_prob: float = 0.0
    seed: int = 7
    sent: list[tuple[float, Command]] = field(default_factory=list)
    port: int = 0

    async def start(self) -> "Proxy":
        self._rng = random.Random(self.seed)
        self._writers: list[asyncio.StreamWriter] = []
        self._tasks: set[asyncio.Task[None]] = set()
        self._handlers: set[asyncio.Task[None]] = set()
        self._server = await asyncio.start_server(self._client, "127.0.0.1", 0)
        self.port = self._server.sockets[0].getsockname()[1]
        return self

    @property
    def url(self) -> str:
        return f"tcp://127.0.0.1:{self.port}"

    async def _client(self, cr: asyncio.StreamReader, cw: asyncio.StreamWriter) -> None:
        me = asyncio.current_task()
        assert me is not None
        self._handlers.add(me)
        try:
            await self._serve(cr, cw)
        finally:
            self._handlers.discard(me)

    async def _serve(self, cr: asyncio.StreamReader, cw: asyncio.StreamWriter) -> None:
        sr, sw = await asyncio.open_connection("127.0.0.1", self.upstream_port)
        self._writers += [cw, sw]
        parser = StreamParser()
        up = asyncio.create_task(self._pump(cr, sw, parser))
        down = asyncio.create_task(self._pump(sr, cw, None))
        self._tasks |= {up, down}
        await asyncio.wait({up, down}, return_when=asyncio.FIRST_COMPLETED)
        for t in (up, down):
            t.cancel()
        for w in (cw, sw):
            w.close()

    async def _pump(
        self, r: asyncio.StreamReader, w: asyncio.StreamWriter, parser: StreamParser | None
    ) -> None:
        with contextlib.suppress(ConnectionError, OSError):
            while data := await r.read(4096):
                if parser is not None:  # client → server: record, forward unless frozen
                    now = time.monotonic()
                    self.sent += [(now, decode_command(p)) for p in parser.feed(data)]
                    if not self.frozen:
                        w.write(data)
                    continue
                if self.frozen:
                    continue
                if self.delay_s:
                    await asyncio.sleep(self.delay_s)
                if self.garbage_prob and self._rng.random() < self.garbage_prob:
                    w.write(self._rng.randbytes(self._rng.randrange(1, 40)))
                if self.dribble:
                    pos = 0
                    while pos < len(data):
                        n = self._rng.randrange(1, 4)
                        w.write(data[pos : pos + n])
                        pos += n
                        await asyncio.sleep(0.001)
                else:
                    w.write(data)

    def kill(self) -> None:
        """Cut every connection at once (as a crashed server does: RST/EOF)."""
        for w in self._writers:
            w.transport.abort()
        self._writers.clear()

    async def close(self) -> None:
        self.kill()
        self._server.close()
        for t in self._tasks:
            t.cancel()
        for _ in range(100):  # let the handlers see the cut and return
            if not self._handlers:
                break
            await asyncio.sleep(0.01)
