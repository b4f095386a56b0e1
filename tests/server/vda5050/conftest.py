"""A real Mosquitto on a free loopback port, a runtime over the simulated robot on the
courtyard map, the VDA 5050 bridge on it, and a small master control."""

from __future__ import annotations

import asyncio
import shutil
import socket
import subprocess
import time
from collections.abc import AsyncIterator, Iterator
from dataclasses import dataclass, replace
from pathlib import Path

import pytest

from core.geometry import Pose
from core.localization.registry import LocalizerName, make_localizer
from core.maps import load_map
from core.robot import P3DX
from core.sim.plant import PlantOptions, with_profile
from server.arcos.firmware import SimFirmware
from server.arcos.sim_world import build_simulated_robot
from server.robots import SimRobot
from server.runtime import Runtime, RuntimeOptions
from server.vda5050 import Vda5050Bridge, Vda5050Settings
from server.vda5050.master import MasterControl

MOSQUITTO = shutil.which("mosquitto") or "/usr/sbin/mosquitto"
#: Simulated seconds per wall second of the robot (legs of a few metres take well under 1 s).
SIM_SPEED = 30.0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class Broker:
    """A mosquitto process the tests may kill and start again on the same port."""

    port: int
    config: Path
    process: subprocess.Popen[bytes] | None = None

    @property
    def url(self) -> str:
        return f"mqtt://127.0.0.1:{self.port}"

    def start(self) -> None:
        self.process = subprocess.Popen(
            [MOSQUITTO, "-c", str(self.config)],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", self.port)) == 0:
                    return
            time.sleep(0.02)
        raise RuntimeError(f"mosquitto did not listen on port {self.port} within 10 s")

    def kill(self) -> None:
        if self.process is not None:
            self.process.kill()
            self.process.wait(5.0)
            self.process = None


@pytest.fixture
def broker(tmp_path: Path) -> Iterator[Broker]:
    if not Path(MOSQUITTO).exists():
        pytest.fail("mosquitto is not installed; run tools/install-system-deps")
    port = free_port()
    config = tmp_path / "mosquitto.conf"
    config.write_text(f"listener {port} 127.0.0.1\nallow_anonymous true\npersistence false\n")
    b = Broker(port, config)
    b.start()
    yield b
    b.kill()


def link_settings(broker_url: str, **overrides: object) -> Vda5050Settings:
    """The vehicle's settings for a test broker (fast reconnects)."""
    values: dict[str, object] = {
        "broker": broker_url,
        "manufacturer": "carga",
        "serial_number": "test-1",
        "reconnect_min_s": 0.1,
        "reconnect_max_s": 0.5,
        "driving_state_interval_s": 0.5,
        "pick_drop_s": 2.0,
    }
    values.update(overrides)
    return Vda5050Settings.model_validate(values)


async def start_runtime(
    tmp_path: Path,
    map_name: str = "courtyard",
    sim_speed: float = SIM_SPEED,
    plant_profile: str = "ideal",
    localization: LocalizerName | None = None,
) -> Runtime:
    """A started runtime over the simulated robot on a map in maps/ (as the console's), the
    simulation ``sim_speed`` times real time, the plant of ``plant_profile`` and the runtime's
    own localizer unless ``localization`` names one."""
    maps = Path(__file__).resolve().parents[3] / "maps"
    world = maps / f"{map_name}.world.yaml"
    loop_hz = 10.0
    body, start = build_simulated_robot(
        maps / f"{map_name}.yaml",
        world if world.exists() else None,
        plant=replace(with_profile(PlantOptions(), plant_profile), cycle_s=1.0 / loop_hz),
    )
    robot = SimRobot(SimFirmware(body, start), speed=sim_speed)
    grid = load_map(maps / f"{map_name}.yaml")
    runtime = Runtime(
        robot,
        grid,
        tmp_path,
        options=RuntimeOptions(loop_hz=loop_hz, planning="thread"),
        initial_pose=start,
        localizer=make_localizer(localization, grid, P3DX, start) if localization else None,
    )
    await runtime.start()
    await robot.next_observation(5.0)
    return runtime


def true_pose(runtime: Runtime) -> Pose:
    """Where the simulated robot really is (the simulator's truth, never the localized pose)."""
    return runtime.robot.true_pose  # type: ignore[attr-defined]


@dataclass
class Rig:
    runtime: Runtime
    bridge: Vda5050Bridge
    master: MasterControl
    broker: Broker


@pytest.fixture
async def rig(broker: Broker, tmp_path: Path) -> AsyncIterator[Rig]:
    runtime = await start_runtime(tmp_path)
    settings = link_settings(broker.url)
    bridge = Vda5050Bridge(runtime, settings)
    async with MasterControl(settings) as master:
        await bridge.start()
        await master.wait_for("connection", lambda m: m["connectionState"] == "ONLINE", 10.0)
        await master.wait_for("state", lambda m: True, 10.0)
        try:
            yield Rig(runtime, bridge, master, broker)
        finally:
            async with asyncio.timeout(10.0):  # a hang here is a bug: fail, do not wait
                await bridge.stop()
            async with asyncio.timeout(10.0):
                await runtime.stop()
