"""The console's one validated settings object, from ``CARGA_*`` environment variables.

Built on pydantic-settings: each field ``name`` is read from ``CARGA_NAME`` (the map and the
world from ``CARGA_MAP`` and ``CARGA_WORLD``); lists are comma-separated
(``CARGA_CORS_ORIGINS=http://a,http://b``) or JSON. Keyword arguments win over the
environment.
"""

from __future__ import annotations

import json
import socket
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from contextvars import ContextVar
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field, ValidationError, field_validator
from pydantic_settings import (
    BaseSettings,
    EnvSettingsSource,
    NoDecode,
    PydanticBaseSettingsSource,
    SettingsConfigDict,
)

from core.catalogue import DEFAULT_PLANNER, PlannerName
from core.sim.plant import PLANT_PROFILES
from server.api.auth import parse_tokens
from server.data import data_dir

AuthMode = Literal["tokens", "open"]
#: ``CARGA_WORK_SOURCE``: ``auto`` is ``vda5050`` when ``CARGA_VDA5050_BROKER`` is set, else
#: ``jobs`` (resolved by :func:`server.vda5050.work_source.resolve_work_source`).
WorkSourceChoice = Literal["auto", "jobs", "vda5050"]
#: A list read from one variable: comma-separated, or a JSON array.
EnvList = Annotated[list[str], NoDecode]
_MAPS = data_dir("maps")
#: The environment :meth:`Settings.from_env` reads instead of ``os.environ`` (per call).
_ENV: ContextVar[Mapping[str, str] | None] = ContextVar("carga_settings_env", default=None)


class _EnvSource(EnvSettingsSource):
    """The ``CARGA_*`` variables of ``os.environ``, or of the mapping ``from_env`` was given."""

    def _load_env_vars(self) -> Mapping[str, str | None]:
        env = _ENV.get()
        if env is None:
            return super()._load_env_vars()
        return {(k if self.case_sensitive else k.lower()): v for k, v in env.items()}


@contextmanager
def _reading(env: Mapping[str, str] | None) -> Iterator[None]:
    token = _ENV.set(env)
    try:
        yield
    finally:
        _ENV.reset(token)


class Settings(BaseSettings):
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
        trusted_hosts: the names the console answers to in the Host header
            (``CARGA_TRUSTED_HOSTS``).
        max_body_bytes: the largest request body accepted (``CARGA_MAX_BODY_BYTES``).
        localization: where the navigator's pose comes from: ``mcl`` (Monte Carlo
            localization on the map) or ``odometry`` (``CARGA_LOCALIZATION``).
        plant_profile: the simulated robot's plant profile (``CARGA_PLANT_PROFILE``).
        runs_keep: how many run logs are kept; older ones are deleted (``CARGA_RUNS_KEEP``).
        jobs_lease_s: wall seconds a console holds a job without renewing its lease; another
            console takes the job over after that (``CARGA_JOBS_LEASE_S``).
        jobs_heartbeat_s: wall seconds between lease renewals, at most a third of the lease
            (``CARGA_JOBS_HEARTBEAT_S``).
        database_statement_timeout_s: PostgreSQL statements running longer are cancelled, so
            a stuck lock or a half-open connection cannot block the store
            (``CARGA_DATABASE_STATEMENT_TIMEOUT_S``).
        work_source: where the robot's work comes from, one source at a time: ``jobs`` (the
            MES queue; VDA 5050 orders are refused), ``vda5050`` (a master control; the jobs
            dispatcher does not run and REST goals and jobs are refused with 409) or ``auto``
            (``vda5050`` when ``CARGA_VDA5050_BROKER`` is set, else ``jobs``)
            (``CARGA_WORK_SOURCE``).
    """

    model_config = SettingsConfigDict(
        env_prefix="CARGA_", extra="forbid", validate_by_name=True, validate_default=True
    )

    data_dir: Path = Path("data")
    tokens: str = ""
    auth: AuthMode = "tokens"
    viser_port: int = Field(default=8080, ge=0, le=65535)
    cors_origins: EnvList = Field(default_factory=list)
    database_url: str = ""
    max_map_upload_bytes: int = Field(default=8 * 1024 * 1024, gt=0)
    robot: str = "sim"
    map_path: Path = Field(default=_MAPS / "courtyard.yaml", validation_alias="CARGA_MAP")
    world_path: Path | None = Field(
        default=_MAPS / "courtyard.world.yaml", validation_alias="CARGA_WORLD"
    )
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
    jobs_planner: PlannerName = DEFAULT_PLANNER
    jobs_avoid: Literal["costmap", "impedance", "none"] = "costmap"
    jobs_poll_s: float = Field(default=0.5, gt=0, le=60)
    jobs_webhook_url: str = ""
    jobs_webhook_secret: str = ""
    trusted_hosts: EnvList = Field(
        default_factory=lambda: ["localhost", "127.0.0.1", "::1", "testserver"]
    )
    max_body_bytes: int = Field(default=16 * 1024 * 1024, gt=0)
    localization: Literal["mcl", "odometry"] = "mcl"
    plant_profile: str = Field(default="uncalibrated", min_length=1)
    runs_keep: int = Field(default=200, ge=1)
    jobs_lease_s: float = Field(default=15.0, gt=0, le=3600)
    jobs_heartbeat_s: float = Field(default=3.0, gt=0, le=1200)
    database_statement_timeout_s: float = Field(default=10.0, gt=0, le=600)
    work_source: WorkSourceChoice = "auto"

    @field_validator("plant_profile")
    @classmethod
    def _known_profile(cls, value: str) -> str:
        if value not in PLANT_PROFILES:
            raise ValueError(f"unknown plant profile {value!r}; known: {', '.join(PLANT_PROFILES)}")
        return value

    @field_validator("tokens")
    @classmethod
    def _tokens_well_formed(cls, value: str) -> str:
        parse_tokens(value)
        return value

    @field_validator("cors_origins", "trusted_hosts", mode="before")
    @classmethod
    def _split_list(cls, value: Any) -> Any:
        """``a, b`` or ``["a", "b"]`` from the environment → ``["a", "b"]``."""
        if not isinstance(value, str):
            return value
        if value.lstrip().startswith("["):
            return json.loads(value)
        return [item.strip() for item in value.split(",") if item.strip()]

    @classmethod
    def settings_customise_sources(
        cls,
        settings_cls: type[BaseSettings],
        init_settings: PydanticBaseSettingsSource,
        env_settings: PydanticBaseSettingsSource,
        dotenv_settings: PydanticBaseSettingsSource,
        file_secret_settings: PydanticBaseSettingsSource,
    ) -> tuple[PydanticBaseSettingsSource, ...]:
        """Keyword arguments first, then the environment (``from_env``'s mapping if given)."""
        return init_settings, _EnvSource(settings_cls), dotenv_settings, file_secret_settings

    @classmethod
    def from_env(cls, env: Mapping[str, str] | None = None, **overrides: Any) -> Settings:
        """Settings from ``CARGA_*`` variables (``env`` defaults to ``os.environ``); the
        keyword arguments (field names) win over them."""
        try:
            with _reading(env):
                return cls(**overrides)
        except ValidationError as err:
            raise SettingsError(_explain(err, overrides)) from None


class SettingsError(ValueError):
    """A setting is malformed; the message names the variable, its value and what it must be."""


def _explain(err: ValidationError, overrides: Mapping[str, Any]) -> str:
    """One line per bad setting, named as the operator wrote it (variable or keyword)."""
    lines = []
    for e in err.errors():
        name = str(e["loc"][0]) if e["loc"] else ""
        field = Settings.model_fields.get(name)
        alias = field.validation_alias if field is not None else None
        var = alias if isinstance(alias, str) else "CARGA_" + name.upper()
        where = name if name in overrides else f"{name} ({var})"
        msg = str(e.get("ctx", {}).get("error", e["msg"]))
        lines.append(f"setting {where} = {e.get('input')!r}: {msg}")
    return "; ".join(lines)
