"""Settings of the VDA 5050 link, from ``CARGA_VDA5050_*`` environment variables."""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Literal
from urllib.parse import urlsplit

from pydantic import BaseModel, Field, field_validator

from core.catalogue import DEFAULT_PLANNER, PlannerName

#: Characters VDA 5050 2.1 §6.2 recommends for ids and topic levels (no ``/``, ``$``, ``+``, ``#``).
_TOPIC_LEVEL_PATTERN = r"^[A-Za-z0-9_.:\-]+$"


class Vda5050Settings(BaseModel):
    """How carga talks to a VDA 5050 master control.

    Args:
        broker: ``mqtt://host:port`` or ``mqtts://host:port`` (TLS); empty: the link is off
            (``CARGA_VDA5050_BROKER``).
        manufacturer: the vehicle's manufacturer, a topic level (``CARGA_VDA5050_MANUFACTURER``).
        serial_number: the vehicle's serial number, a topic level
            (``CARGA_VDA5050_SERIAL_NUMBER``).
        interface_name: the first topic level (``CARGA_VDA5050_INTERFACE_NAME``; the standard's
            example ``uagv``).
        username: broker user name (``CARGA_VDA5050_USERNAME``).
        password: broker password (``CARGA_VDA5050_PASSWORD``).
        tls_ca_file: CA bundle for ``mqtts://`` (``CARGA_VDA5050_TLS_CA_FILE``; empty: the
            system's).
        tls_insecure: skip the broker certificate's host-name check
            (``CARGA_VDA5050_TLS_INSECURE``; test brokers only).
        keepalive_s: MQTT keep-alive (the standard suggests about 15 s)
            (``CARGA_VDA5050_KEEPALIVE_S``).
        reconnect_min_s: first wait before reconnecting; doubles up to ``reconnect_max_s``
            (``CARGA_VDA5050_RECONNECT_MIN_S``).
        reconnect_max_s: longest wait between reconnects (``CARGA_VDA5050_RECONNECT_MAX_S``).
        state_interval_s: a state is sent at least this often (the standard: ≤ 30 s)
            (``CARGA_VDA5050_STATE_INTERVAL_S``).
        driving_state_interval_s: how often a state is sent while driving
            (``CARGA_VDA5050_DRIVING_STATE_INTERVAL_S``).
        visualization_interval_s: how often the pose goes to ``visualization``; 0 sends none
            (``CARGA_VDA5050_VISUALIZATION_INTERVAL_S``).
        deviation_xy_m: a node's allowed XY deviation when the order gives none
            (``CARGA_VDA5050_DEVIATION_XY_M``).
        deviation_theta_rad: a node's allowed heading deviation when the order gives none
            (``CARGA_VDA5050_DEVIATION_THETA_RAD``).
        pick_drop_s: robot seconds a ``pick`` or ``drop`` lasts unless its ``duration``
            parameter says otherwise (``CARGA_VDA5050_PICK_DROP_S``).
        planner: planner of the legs between nodes (``CARGA_VDA5050_PLANNER``).
        protocol: the MQTT protocol version to speak (``CARGA_VDA5050_PROTOCOL``).
    """

    broker: str = ""
    manufacturer: str = Field(default="carga", pattern=_TOPIC_LEVEL_PATTERN, max_length=64)
    serial_number: str = Field(default="p3dx-1", pattern=_TOPIC_LEVEL_PATTERN, max_length=64)
    interface_name: str = Field(default="uagv", pattern=_TOPIC_LEVEL_PATTERN, max_length=64)
    username: str = ""
    password: str = ""
    tls_ca_file: Path | None = None
    tls_insecure: bool = False
    keepalive_s: int = Field(default=15, ge=1, le=3600)
    reconnect_min_s: float = Field(default=0.5, gt=0, le=60)
    reconnect_max_s: float = Field(default=10.0, gt=0, le=600)
    state_interval_s: float = Field(default=30.0, gt=0, le=30)
    driving_state_interval_s: float = Field(default=1.0, gt=0, le=30)
    visualization_interval_s: float = Field(default=0.2, ge=0, le=60)
    deviation_xy_m: float = Field(default=0.15, gt=0, le=10)
    deviation_theta_rad: float = Field(default=math.radians(10.0), gt=0, le=math.pi)
    pick_drop_s: float = Field(default=5.0, ge=0, le=3600)
    planner: PlannerName = DEFAULT_PLANNER
    protocol: Literal["3.1.1", "5"] = "3.1.1"

    @field_validator("broker")
    @classmethod
    def _broker_url(cls, value: str) -> str:
        if value:
            broker_address(value)
        return value

    @property
    def enabled(self) -> bool:
        """Whether a broker is configured (the link runs only then)."""
        return bool(self.broker)

    @property
    def tls(self) -> bool:
        """Whether the broker URL asks for TLS (``mqtts://``)."""
        return self.broker.startswith("mqtts://")

    @classmethod
    def from_env(cls, env: Mapping[str, str] | None = None, **overrides: object) -> Vda5050Settings:
        """Settings from ``CARGA_VDA5050_*`` variables (``env`` defaults to ``os.environ``)."""
        env = os.environ if env is None else env
        prefix = "CARGA_VDA5050_"
        values: dict[str, object] = {}
        for name in cls.model_fields:
            var = prefix + name.upper()
            if var in env:
                values[name] = env[var]
        values.update(overrides)
        return cls.model_validate(values)


def broker_address(url: str) -> tuple[str, int]:
    """Host and port of an ``mqtt://`` or ``mqtts://`` URL (ports 1883 and 8883 by default).

    Raises:
        ValueError: the URL has another scheme, no host, or a bad port.
    """
    parts = urlsplit(url)
    if parts.scheme not in ("mqtt", "mqtts") or not parts.hostname:
        raise ValueError(
            "CARGA_VDA5050_BROKER must look like mqtt://host:port or mqtts://host:port; "
            f"got {url!r}"
        )
    try:
        port = parts.port
    except ValueError:
        raise ValueError(f"CARGA_VDA5050_BROKER has a bad port: {url!r}") from None
    return parts.hostname, port or (8883 if parts.scheme == "mqtts" else 1883)
