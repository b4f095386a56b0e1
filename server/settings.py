"""The console's one validated settings object, from ``CARGA_*`` environment variables."""

from __future__ import annotations

import os
import socket
from collections.abc import Mapping
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, Field, field_validator

from server.api.auth import parse_tokens

AuthMode = Literal["tokens", "open"]


class Settings(BaseModel):
    """Console configuration.

    Args:
        data_dir: where runs, jobs and uploaded maps are kept (``CARGA_DATA_DIR``).
        tokens: ``role:secret`` pairs, comma-separated (``CARGA_TOKENS``).
        auth: ``tokens`` (bearer tokens required) or ``open`` (no login; local use only)
            (``CARGA_AUTH``).
        viser_port: port of the 3-D scene; 0 picks a free one (``CARGA_VISER_PORT``).
        cors_origins: browser origins allowed to call the API (``CARGA_CORS_ORIGINS``).
        database_url: ``sqlite:///path`` or ``postgresql://…`` for the jobs queue
            (``CARGA_DATABASE_URL``; default a SQLite file in the data directory).
        max_map_upload_bytes: the largest map file ``POST /maps`` accepts.
        robot: ``sim`` (in process), ``tcp://host:port`` or ``serial:///dev/tty…``
            (``CARGA_ROBOT``).
        map_path: the map to start on (``CARGA_MAP``).
        world_path: obstacles the map lacks, for the simulated robot (``CARGA_WORLD``).
        sim_speed: simulated seconds per wall second (``CARGA_SIM_SPEED``).
        loop_hz: navigation loop rate in robot time (``CARGA_LOOP_HZ``).
        scene: serve the viser 3-D scene (``CARGA_SCENE``).
        scene_embed: how the dashboard embeds the scene: ``direct`` (an iframe on the viser
            port) or ``relay`` (through this app's ``/viser/``; one port) (``CARGA_SCENE_EMBED``).
        viser_host: the address the scene listens on (``CARGA_VISER_HOST``; keep the
            loopback default with ``relay``).
        planning: plan in a worker ``process`` (default; the loop never waits for the
            interpreter lock) or a ``thread`` (starts faster) (``CARGA_PLANNING``).
        console_id: this console's (robot's) name in the jobs queue; keep it stable so that a
            restarted console resumes its jobs (``CARGA_CONSOLE_ID``; default the host name).
        jobs_dwell_s: robot seconds of loading/unloading at a station (``CARGA_JOBS_DWELL_S``).
        jobs_auto_confirm: end the dwell by itself; ``false`` waits for a confirm call
            (``CARGA_JOBS_AUTO_CONFIRM``).
        jobs_leg_retries: retries of a failed leg before the job fails
            (``CARGA_JOBS_LEG_RETRIES``).
        jobs_retry_delay_s: robot seconds between tries (``CARGA_JOBS_RETRY_DELAY_S``).
        jobs_battery_min_v: below this the robot takes no job and docks
            (``CARGA_JOBS_BATTERY_MIN_V``).
        jobs_planner: planner of job legs (``CARGA_JOBS_PLANNER``).
        jobs_avoid: obstacle avoidance of job legs (``CARGA_JOBS_AVOID``).
        jobs_poll_s: wall seconds between looks at the shared queue (``CARGA_JOBS_POLL_S``).
        jobs_webhook_url: POST every job event here (``CARGA_JOBS_WEBHOOK_URL``).
        jobs_webhook_secret: sign webhook bodies with HMAC-SHA256
            (``CARGA_JOBS_WEBHOOK_SECRET``).
    """

    data_dir: Path = Path("data")
    tokens: str = ""
    auth: AuthMode = "tokens"
    viser_port: int = Field(default=8080, ge=0, le=65535)
    cors_origins: list[str] = Field(default_factory=list)
    database_url: str = ""
    max_map_upload_bytes: int = Field(default=8 * 1024 * 1024, gt=0)
    robot: str = "sim"
    map_path: Path = Path(__file__).resolve().parents[1] / "maps" / "courtyard.yaml"
    world_path: Path | None = Path(__file__).resolve().parents[1] / "maps" / "courtyard.world.yaml"
    sim_speed: float = Field(default=1.0, gt=0, le=1000)
    loop_hz: float = Field(default=10.0, ge=1, le=100)
    scene: bool = True
    scene_embed: Literal["direct", "relay"] = "direct"
    viser_host: str = "127.0.0.1"
    planning: Literal["process", "thread"] = "process"
    console_id: str = Field(default_factory=socket.gethostname, min_length=1, max_length=64)
    jobs_dwell_s: float = Field(default=5.0, ge=0, le=3600)
    jobs_auto_confirm: bool = True
    jobs_leg_retries: int = Field(default=3, ge=0, le=100)
    jobs_retry_delay_s: float = Field(default=2.0, ge=0, le=600)
    jobs_battery_min_v: float = Field(default=11.5, ge=0, le=60)
    jobs_planner: Literal["astar", "rrt", "rrtstar", "hybrid_astar"] = "hybrid_astar"
    jobs_avoid: Literal["costmap", "impedance", "none"] = "costmap"
    jobs_poll_s: float = Field(default=0.5, gt=0, le=60)
    jobs_webhook_url: str = ""
    jobs_webhook_secret: str = ""

    @field_validator("tokens")
    @classmethod
    def _tokens_well_formed(cls, value: str) -> str:
        parse_tokens(value)
        return value

    @classmethod
    def from_env(cls, env: Mapping[str, str] | None = None, **overrides: object) -> Settings:
        """Settings from ``CARGA_*`` variables (``env`` defaults to ``os.environ``)."""
        env = os.environ if env is None else env
        values: dict[str, object] = {}
        names = {
            "CARGA_DATA_DIR": "data_dir",
            "CARGA_TOKENS": "tokens",
            "CARGA_AUTH": "auth",
            "CARGA_VISER_PORT": "viser_port",
            "CARGA_DATABASE_URL": "database_url",
            "CARGA_MAX_MAP_UPLOAD_BYTES": "max_map_upload_bytes",
            "CARGA_ROBOT": "robot",
            "CARGA_MAP": "map_path",
            "CARGA_WORLD": "world_path",
            "CARGA_SIM_SPEED": "sim_speed",
            "CARGA_LOOP_HZ": "loop_hz",
            "CARGA_SCENE": "scene",
            "CARGA_SCENE_EMBED": "scene_embed",
            "CARGA_VISER_HOST": "viser_host",
            "CARGA_PLANNING": "planning",
            "CARGA_CONSOLE_ID": "console_id",
            "CARGA_JOBS_DWELL_S": "jobs_dwell_s",
            "CARGA_JOBS_AUTO_CONFIRM": "jobs_auto_confirm",
            "CARGA_JOBS_LEG_RETRIES": "jobs_leg_retries",
            "CARGA_JOBS_RETRY_DELAY_S": "jobs_retry_delay_s",
            "CARGA_JOBS_BATTERY_MIN_V": "jobs_battery_min_v",
            "CARGA_JOBS_PLANNER": "jobs_planner",
            "CARGA_JOBS_AVOID": "jobs_avoid",
            "CARGA_JOBS_POLL_S": "jobs_poll_s",
            "CARGA_JOBS_WEBHOOK_URL": "jobs_webhook_url",
            "CARGA_JOBS_WEBHOOK_SECRET": "jobs_webhook_secret",
        }
        for var, field in names.items():
            if var in env:
                values[field] = env[var]
        if "CARGA_CORS_ORIGINS" in env:
            values["cors_origins"] = [
                o.strip() for o in env["CARGA_CORS_ORIGINS"].split(",") if o.strip()
            ]
        values.update(overrides)
        return cls.model_validate(values)
