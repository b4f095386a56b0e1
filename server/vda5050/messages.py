"""Topics, headers and the messages carga sends that do not depend on an order: connection,
visualization and the P3-DX factsheet (VDA 5050 2.1.0)."""

from __future__ import annotations

import datetime as dt
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

from core.geometry import Pose
from core.robot import RobotModel
from server.vda5050.schemas import Topic
from server.vda5050.settings import Vda5050Settings

if TYPE_CHECKING:  # order.py imports this module
    from server.vda5050.order import Node

#: The protocol version carga speaks; orders whose header has the same major version are read.
PROTOCOL_VERSION = "2.1.0"
PROTOCOL_MAJOR = 2

#: Height of the Pioneer 3-DX body, from the Adept MobileRobots Pioneer 3-DX datasheet (237 mm).
P3DX_HEIGHT_M = 0.237

#: The largest headerId (uint32 in VDA 5050 2.1 §6.1); counters wrap to 0 after it.
_HEADER_ID_MAX = 2**32 - 1

ConnectionState = Literal["ONLINE", "OFFLINE", "CONNECTIONBROKEN"]


def timestamp(now: dt.datetime | None = None) -> str:
    """ISO 8601 UTC with hundredths of a second and a ``Z`` (2.1's ``…:03.12Z``)."""
    now = (now or dt.datetime.now(dt.UTC)).astimezone(dt.UTC)
    return now.strftime("%Y-%m-%dT%H:%M:%S.") + f"{now.microsecond // 10000:02d}Z"


def topic_base(settings: Vda5050Settings) -> str:
    """``interfaceName/v2/manufacturer/serialNumber`` (the prefix of every topic)."""
    return (
        f"{settings.interface_name}/v{PROTOCOL_MAJOR}/{settings.manufacturer}/"
        f"{settings.serial_number}"
    )


def topic_name(settings: Vda5050Settings, topic: Topic) -> str:
    """The full MQTT topic of one message kind."""
    return f"{topic_base(settings)}/{topic}"


@dataclass
class Headers:
    """One headerId counter per topic (VDA 5050 2.1 §6.1): each send takes the next id.

    Args:
        manufacturer: the header's ``manufacturer``.
        serial_number: the header's ``serialNumber``.
        clock: the UTC time of a message (tests may fix it).
    """

    manufacturer: str
    serial_number: str
    clock: Callable[[], dt.datetime] = field(default=lambda: dt.datetime.now(dt.UTC))
    _next: dict[str, int] = field(default_factory=dict)

    def header(self, topic: Topic) -> dict[str, Any]:
        """The header fields of the next message on ``topic``."""
        header_id = self._next.get(topic, 0)
        self._next[topic] = 0 if header_id >= _HEADER_ID_MAX else header_id + 1
        return {
            "headerId": header_id,
            "timestamp": timestamp(self.clock()),
            "version": PROTOCOL_VERSION,
            "manufacturer": self.manufacturer,
            "serialNumber": self.serial_number,
        }


def connection_message(headers: Headers, state: ConnectionState) -> dict[str, Any]:
    """A ``connection`` message (ONLINE, OFFLINE, or the last will's CONNECTIONBROKEN)."""
    return {**headers.header("connection"), "connectionState": state}


def agv_position(pose: Pose, map_id: str, initialized: bool, score: float | None) -> dict[str, Any]:
    """``agvPosition`` from a map-frame pose (theta wrapped to [-π, π])."""
    position: dict[str, Any] = {
        "x": pose.x,
        "y": pose.y,
        "theta": math.atan2(math.sin(pose.theta), math.cos(pose.theta)),
        "mapId": map_id,
        "positionInitialized": initialized,
    }
    if score is not None and math.isfinite(score):
        position["localizationScore"] = min(1.0, max(0.0, score))
    return position


def velocity(v_mps: float, omega_radps: float) -> dict[str, float]:
    """``velocity`` in the vehicle frame (a differential drive has no ``vy``)."""
    return {"vx": v_mps, "vy": 0.0, "omega": omega_radps}


def visualization_message(
    headers: Headers, position: dict[str, Any] | None, speed: dict[str, float] | None
) -> dict[str, Any]:
    """A ``visualization`` message: the pose and velocity, sent faster than ``state``."""
    message = headers.header("visualization")
    if position is not None:
        message["agvPosition"] = position
    if speed is not None:
        message["velocity"] = speed
    return message


#: Actions carga runs, with where they may run and how they block (the factsheet lists them).
SUPPORTED_ACTIONS: dict[str, tuple[str, ...]] = {
    "startPause": ("INSTANT",),
    "stopPause": ("INSTANT",),
    "cancelOrder": ("INSTANT",),
    "stateRequest": ("INSTANT",),
    "factsheetRequest": ("INSTANT",),
    "initPosition": ("INSTANT",),
    "pick": ("NODE", "EDGE"),
    "drop": ("NODE", "EDGE"),
}

#: The parameters of the actions that take any: (key, valueDataType, optional).
_ACTION_PARAMETERS: dict[str, tuple[tuple[str, str, bool], ...]] = {
    "initPosition": (
        ("x", "NUMBER", False),
        ("y", "NUMBER", False),
        ("theta", "NUMBER", False),
        ("mapId", "STRING", True),
    ),
    "pick": (("duration", "NUMBER", True),),
    "drop": (("duration", "NUMBER", True),),
}

#: Optional order fields carga uses; any other optional field makes an order an ``orderError``.
SUPPORTED_OPTIONAL = (
    "order.nodes.nodePosition",
    "order.nodes.nodePosition.theta",
    "order.nodes.nodePosition.allowedDeviationXY",
    "order.nodes.nodePosition.allowedDeviationTheta",
    "order.edges.maxSpeed",
)


def factsheet_message(
    headers: Headers, model: RobotModel, settings: Vda5050Settings
) -> dict[str, Any]:
    """The P3-DX factsheet: a differential-drive carrier that localizes on its map."""
    length_m = model.length_front_m + model.length_rear_m
    half_w = model.width_m / 2
    actions = [
        {
            "actionType": name,
            "actionScopes": list(scopes),
            "actionParameters": [
                {"key": key, "valueDataType": kind, "isOptional": optional}
                for key, kind, optional in _ACTION_PARAMETERS.get(name, ())
            ],
        }
        for name, scopes in SUPPORTED_ACTIONS.items()
    ]
    return {
        **headers.header("factsheet"),
        "typeSpecification": {
            "seriesName": "Pioneer 3-DX",
            "seriesDescription": "carga navigation stack on an ARCOS differential-drive robot",
            "agvKinematic": "DIFF",
            "agvClass": "CARRIER",
            "maxLoadMass": model.max_payload_kg,
            "localizationTypes": ["NATURAL"],
            "navigationTypes": ["AUTONOMOUS"],
        },
        "physicalParameters": {
            "speedMin": 0.0,
            "speedMax": model.max_speed_mps,
            "accelerationMax": model.accel_mps2,
            "decelerationMax": model.accel_mps2,
            "heightMax": P3DX_HEIGHT_M,
            "width": model.width_m,
            "length": length_m,
        },
        "protocolLimits": {
            "maxStringLens": {"topicSerialLen": 64, "topicElemLen": 64, "idLen": 128},
            "maxArrayLens": {"order.nodes": 1000, "order.edges": 999, "instantActions": 100},
            "timing": {
                "minOrderInterval": 0.1,
                "minStateInterval": 0.1,
                "defaultStateInterval": settings.state_interval_s,
                "visualizationInterval": settings.visualization_interval_s,
            },
        },
        "protocolFeatures": {
            "optionalParameters": [
                {"parameter": p, "support": "SUPPORTED"} for p in SUPPORTED_OPTIONAL
            ],
            "agvActions": actions,
        },
        "agvGeometry": {
            "envelopes2d": [
                {
                    "set": "base",
                    "polygonPoints": [
                        {"x": model.length_front_m, "y": half_w},
                        {"x": -model.length_rear_m, "y": half_w},
                        {"x": -model.length_rear_m, "y": -half_w},
                        {"x": model.length_front_m, "y": -half_w},
                    ],
                }
            ],
        },
        "loadSpecification": {"loadPositions": ["top"]},
    }


#: Battery voltages read as empty and full: a P3-DX runs on 12 V sealed lead-acid batteries;
#: 11.0 V empty and 12.8 V full is an assumption (carga has no discharge curve of them).
_BATTERY_EMPTY_V, _BATTERY_FULL_V = 11.0, 12.8


def node_state(node: Node) -> dict[str, Any]:
    """A ``nodeState`` of ``state.nodeStates`` (its position, when the node has one)."""
    state: dict[str, Any] = {
        "nodeId": node.node_id, "sequenceId": node.sequence_id, "released": node.released,
    }  # fmt: skip
    p = node.position
    if p is not None:
        state["nodePosition"] = {"x": p.x_m, "y": p.y_m, "mapId": p.map_id}
        if p.theta_rad is not None:
            state["nodePosition"]["theta"] = p.theta_rad
    return state


def battery_state(volts: float) -> dict[str, Any]:
    """``state.batteryState`` from the battery voltage (``nan``: not reported)."""
    if not math.isfinite(volts):
        return {"batteryCharge": 0.0, "charging": False}
    span = _BATTERY_FULL_V - _BATTERY_EMPTY_V
    charge = 100.0 * min(1.0, max(0.0, (volts - _BATTERY_EMPTY_V) / span))
    return {"batteryCharge": charge, "batteryVoltage": volts, "charging": False}
