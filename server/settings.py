"""The console's one validated settings object, from ``CARGA_*`` environment variables."""

from __future__ import annotations

import os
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
