"""The load generator's raw HTTP/1.1 client reads answers however they are split, reuses its
connections, and reports a connection that closes unanswered."""

from __future__ import annotations

import asyncio

import pytest

from bench.console_load import HttpClient


async def test_answers_split_across_packets_are_read_and_connections_reused() -> None:
    seen: list[bytes] = []
    connections = 0

    async def serve(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        nonlocal connections
        connections += 1
        while True:
            head = await reader.readuntil(b"\r\n\r\n")
            length = [l for l in head.split(b"\r\n") if l.lower().startswith(b"content-length")]
            body = await reader.readexactly(int(length[0].split(b":")[1])) if length else b""
            seen.append(head.split(b"\r\n", 1)[0] + b" " + body)
            status = b"404 Not Found" if b"/missing" in head else b"200 OK"
            answer = b'{"ok": true, "padding": "' + b"x" * 3000 + b'"}'
            whole = b"HTTP/1.1 " + status + b"\r\nContent-Length: %d\r\n\r\n" % len(answer) + answer
            cuts = [0, 10, 30, 2000, len(whole)]  # the head and the body in pieces
            for a, b in zip(cuts, cuts[1:], strict=False):
                writer.write(whole[a:b])
                await writer.drain()
                await asyncio.sleep(0.002)

    server = await asyncio.start_server(serve, "127.0.0.1", 0)
    port = server.sockets[0].getsockname()[1]
    client = HttpClient("127.0.0.1", port, {"Authorization": "Bearer t"})
    try:
        assert await client.call("GET", "/a") == 200
        assert await client.call("POST", "/b", {"goal": 1}) == 200
        assert await client.call("GET", "/missing") == 404
        assert connections == 1  # one after another: the same connection every time
        assert seen == [b"GET /a HTTP/1.1 ", b'POST /b HTTP/1.1 {"goal": 1}',
                        b"GET /missing HTTP/1.1 "]  # fmt: skip
        answers = await asyncio.gather(*(client.call("GET", f"/c{k}") for k in range(3)))
        assert answers == [200, 200, 200] and connections == 3  # in flight at once: 3
    finally:
        client.close()
        server.close()


async def test_a_connection_closed_without_an_answer_is_an_error() -> None:
    async def serve(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        await reader.readuntil(b"\r\n\r\n")
        writer.write(b"HTTP/1.1 200 OK\r\nContent-Length: 100\r\n\r\nonly part")
        await writer.drain()
        writer.close()

    server = await asyncio.start_server(serve, "127.0.0.1", 0)
    client = HttpClient("127.0.0.1", server.sockets[0].getsockname()[1], {})
    try:
        with pytest.raises(ConnectionError, match="closed the connection"):
            await client.call("GET", "/a")
    finally:
        client.close()
        server.close()


async def test_an_answer_counts_only_once_its_whole_body_has_come() -> None:
    release = asyncio.Event()

    async def serve(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        await reader.readuntil(b"\r\n\r\n")
        writer.write(b"HTTP/1.1 200 OK\r\nContent-Length: 10\r\n\r\n12345")  # half the body
        await writer.drain()
        await release.wait()
        writer.write(b"67890")
        await writer.drain()

    server = await asyncio.start_server(serve, "127.0.0.1", 0)
    client = HttpClient("127.0.0.1", server.sockets[0].getsockname()[1], {})
    try:
        call = asyncio.create_task(client.call("GET", "/a"))
        await asyncio.sleep(0.05)  # the head and half the body are in by now (loopback)
        assert not call.done()
        release.set()
        assert await call == 200
    finally:
        client.close()
        server.close()
