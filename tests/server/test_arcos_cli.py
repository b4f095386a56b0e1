"""`carga sim-server` and `carga robot-check` as processes: the acceptance check, and a
simulator killed (SIGKILL) mid-motion."""

import asyncio
import json
import re
import signal
import sys
import time
from collections.abc import AsyncIterator

import pytest

from core.errors import RobotLinkError
from server.arcos.client import ArcosClient, ClientOptions
from server.robots import ArcosRobot

CARGA = [sys.executable, "-m", "server.cli"]


async def start_sim_server(*args: str) -> tuple[asyncio.subprocess.Process, int]:
    """``carga sim-server`` on a free port (or the ``--port`` in ``args``) and its port."""
    proc = await asyncio.create_subprocess_exec(
        *CARGA, "sim-server", "--port", "0", *args, stderr=asyncio.subprocess.PIPE
    )
    assert proc.stderr is not None
    async with asyncio.timeout(20):
        while line := (await proc.stderr.readline()).decode():
            if m := re.search(r"listening on tcp://127\.0\.0\.1:(\d+)", line):
                return proc, int(m.group(1))
    raise AssertionError("sim-server did not start")


@pytest.fixture
async def sim_server() -> AsyncIterator[tuple[asyncio.subprocess.Process, int]]:
    proc, port = await start_sim_server("--speed", "8")
    yield proc, port
    if proc.returncode is None:
        proc.kill()
    await proc.wait()


async def test_robot_check_against_sim_server_drives_0_2_m_within_5_mm(
    sim_server: tuple[asyncio.subprocess.Process, int],
) -> None:
    _, port = sim_server
    check = await asyncio.create_subprocess_exec(
        *CARGA, "robot-check", "--robot", f"tcp://127.0.0.1:{port}", "--json",
        stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.DEVNULL,
    )  # fmt: skip
    out, _ = await asyncio.wait_for(check.communicate(), 60)
    assert check.returncode == 0
    report = json.loads(out)
    assert report["ok"] is True
    assert (report["name"], report["subtype"]) == ("MobileSim", "p3dx")
    assert report["battery_v"] == pytest.approx(13.0) and report["sonar_count"] == 16
    assert abs(report["forward_m"] - 0.2) < 0.005 and abs(report["back_m"] - 0.2) < 0.005


async def test_robot_check_with_no_robot_fails_with_a_json_error() -> None:
    check = await asyncio.create_subprocess_exec(
        *CARGA, "robot-check", "--robot", "tcp://127.0.0.1:1", "--json",
        stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.PIPE,
    )  # fmt: skip
    out, err = await asyncio.wait_for(check.communicate(), 30)
    assert check.returncode == 2
    assert json.loads(out) == {
        "ok": False,
        "kind": "RobotLinkError",
        "error": json.loads(out)["error"],
    }
    assert b"cannot connect to tcp://127.0.0.1:1" in err


async def test_a_sim_server_killed_mid_motion(
    sim_server: tuple[asyncio.subprocess.Process, int],
) -> None:
    proc, port = sim_server
    client = ArcosClient(f"tcp://127.0.0.1:{port}", ClientOptions(loss_timeout_s=0.5))
    await client.connect()
    await client.enable_motors()
    await client.drive(0.4, 0.0)
    for _ in range(3):
        await client.next_state()
    proc.send_signal(signal.SIGKILL)
    killed = time.monotonic()
    async with asyncio.timeout(1.5):  # never hangs
        async for event in client.events.subscribe():
            if event.kind == "lost":
                break
    assert event.t_s - killed <= 0.5 + 0.2
    assert not client.connected
    await client.close()
    proc2, port2 = await start_sim_server()
    try:
        again = ArcosClient(f"tcp://127.0.0.1:{port2}")
        await again.connect()
        await again.close()
    finally:
        proc2.kill()
        await proc2.wait()


async def test_an_arcos_robot_reports_a_killed_sim_server_and_reconnects_by_itself(
    sim_server: tuple[asyncio.subprocess.Process, int],
) -> None:
    proc, port = sim_server
    link_timeout_s = 1.0
    robot = ArcosRobot(
        f"tcp://127.0.0.1:{port}", ClientOptions(loss_timeout_s=link_timeout_s, reconnect=True)
    )
    await robot.connect()
    await robot.drive(0.3, 0.0)
    before = [await robot.next_observation() for _ in range(3)]
    events = robot.client.events.subscribe()
    proc.send_signal(signal.SIGKILL)
    killed = time.monotonic()
    async with asyncio.timeout(link_timeout_s + 0.5):
        async for event in events:
            if event.kind == "lost":
                break
    assert event.t_s - killed <= link_timeout_s
    assert not robot.link_up
    with pytest.raises(RobotLinkError, match="link is lost"):
        await robot.drive(0.3, 0.0)  # refused at once while down
    await proc.wait()
    proc2, port2 = await start_sim_server("--speed", "8", "--port", str(port))
    try:
        assert port2 == port
        async with asyncio.timeout(15):  # back-off tops out at 4 s
            async for event in events:
                if event.kind == "reconnected":
                    break
        assert robot.link_up
        after = await robot.next_observation()
        assert after.t_s > before[-1].t_s  # robot time runs on across the new session
        await robot.drive(0.2, 0.0)  # the robot takes commands again
        for _ in range(15):
            obs = await robot.next_observation()
        assert obs.v_mps == pytest.approx(0.2, abs=0.03)
        await robot.close()
    finally:
        proc2.kill()
        await proc2.wait()


@pytest.mark.parametrize("flag", [(), ("--allow-sim-exit",)])
async def test_sim_server_process_obeys_sim_exit_only_with_its_flag(flag: tuple[str, ...]) -> None:
    from server.arcos.commands import Cmd

    proc, port = await start_sim_server("--speed", "8", *flag)
    try:
        client = ArcosClient(f"tcp://127.0.0.1:{port}")
        await client.connect()
        await client.send(Cmd.SIM_EXIT, 5)
        if flag:
            async with asyncio.timeout(10):
                assert await proc.wait() == 5  # MobileSim's behaviour, asked for
        else:
            for _ in range(5):
                await client.next_state()  # SIPs keep coming after the command was read
            assert proc.returncode is None  # any client could otherwise stop the simulator
        await client.close()
    finally:
        if proc.returncode is None:
            proc.kill()
        await proc.wait()
