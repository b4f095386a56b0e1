"""The vehicle side of VDA 5050: takes orders and instant actions, keeps the order's progress
and action states, and reports them as a ``state`` message. Driving is :mod:`.driving`'s.

Acceptance follows 2.1 §6.6.2 (Figure 8): a valid order, then either an update of the current
order (older: ``orderUpdateError``; the same: ignored; newer: stitched at the decision point)
or a new order, taken only when the vehicle is idle and stands at its first node. A rejected
message leaves the current order as it is and adds a warning that stays until an order is
accepted. Nothing a master sends raises out of here.
"""

from __future__ import annotations

import inspect
import json
import logging
import math
from collections.abc import Callable
from typing import Any, Literal

from core.errors import CargaError
from core.geometry import Pose
from server.runtime import Runtime
from server.vda5050.actions import ActionBoard, ActionRun, Loads, Scope, pick_drop_duration
from server.vda5050.driving import Driver
from server.vda5050.messages import (
    Headers,
    agv_position,
    battery_state,
    node_state,
    velocity,
)
from server.vda5050.order import (
    Action,
    MessageRejected,
    Node,
    Order,
    check_header,
    parse_order,
    stitch,
)
from server.vda5050.settings import Vda5050Settings
from server.vda5050.traversal import Settling, inside, stops_at
from server.vda5050.work_source import WorkSource, owner_detail

log = logging.getLogger("carga.vda5050")

#: Robot seconds an operator's teleoperation is still reported as ``MANUAL`` after the robot
#: stopped (a dead-man teleoperation stops between commands; the mode must not flicker).
_MANUAL_HOLD_S = 2.0

OperatingMode = Literal["AUTOMATIC", "MANUAL"]


class Vehicle:
    """Order and action bookkeeping of one robot.

    Args:
        runtime: the navigation runtime the orders drive.
        settings: the link's settings (deviations, dwell).
        headers: the header counters of outgoing messages.
    """

    def __init__(
        self,
        runtime: Runtime,
        settings: Vda5050Settings,
        headers: Headers,
        work_source: WorkSource = "vda5050",
    ) -> None:
        self.runtime = runtime
        self.settings = settings
        self.headers = headers
        self.work_source: WorkSource = work_source
        self.board = ActionBoard()
        self.driver = Driver(runtime, settings)
        self.settling = Settling()
        self.order: Order | None = None
        self.next_index = 0  # the next node of ``order`` to traverse
        self.last_node_id = ""
        self.last_node_sequence_id = 0
        self.paused = False
        self.cancelled = False
        self.errors: list[dict[str, Any]] = []
        self.loads = Loads()
        self._entered: set[int] = set()  # sequenceIds of the edges whose actions were queued
        self.factsheet_due = False
        self._cancel_run: ActionRun | None = None
        self._last_t_s: float | None = None
        self._manual_until_s = -math.inf
        self._mode_seen: OperatingMode = "AUTOMATIC"
        #: Called with each node as it is marked traversed (benchmarks judge it on the truth).
        self.on_traverse: Callable[[Node], None] | None = None

    # -- incoming ---------------------------------------------------------------------

    def on_order(self, payload: bytes) -> None:
        """Take, stitch, ignore or reject an order message (never raises)."""
        try:
            message = _decode(payload, "order")
            if self.work_source != "vda5050":
                check_header("order", message)
                raise MessageRejected(
                    "orderError", owner_detail(self.work_source, "this order"),
                    [("orderId", str(message["orderId"]))],
                )  # fmt: skip
            grid = self.runtime.grid
            order = parse_order(message, grid.name, grid.stations)
            self._accept(order)
        except MessageRejected as err:
            self._reject(err)

    def _accept(self, order: Order) -> None:
        current = self.order
        if current is not None and order.order_id == current.order_id:
            ref = [("orderId", order.order_id), ("orderUpdateId", str(order.update_id))]
            if order.update_id < current.update_id:
                raise MessageRejected(
                    "orderUpdateError",
                    f"orderUpdateId {order.update_id} is older than the current "
                    f"{current.update_id}; send a newer update",
                    ref,
                )
            if order.update_id == current.update_id:
                return  # a re-sent update (the master had no state confirming it)
            if self.cancelled:
                raise MessageRejected(
                    "orderUpdateError",
                    f"order {order.order_id!r} was cancelled; send a new order",
                    ref,
                )
            merged = stitch(current, order)
            self.order = merged
            self.board.extend(order.actions(), _scope_in(merged))
            self.errors.clear()
            return
        if not self._idle():
            assert current is not None
            raise MessageRejected(
                "orderError",
                f"order {current.order_id!r} is still active; wait until it is done or send "
                "cancelOrder first",
                [("orderId", order.order_id)],
            )
        start = order.nodes[0]
        if not self._at(start, for_start=True):
            raise MessageRejected(
                "noRouteError",
                f"the order's first node {start.node_id!r} is not where the vehicle stands; "
                "start the order at the vehicle's position (or give the node a larger "
                "allowedDeviationXY)",
                [("orderId", order.order_id), ("nodeId", start.node_id)],
            )
        self.order, self.next_index, self.cancelled = order, 0, False
        self._entered.clear()
        self.board.reset(order.actions(), _scope_in(order))
        self.errors.clear()
        self._traverse()

    def _reject(self, err: MessageRejected) -> None:
        log.info("vda5050: rejected (%s): %s", err.error_type, err.description)
        entry: dict[str, Any] = {
            "errorType": err.error_type,
            "errorLevel": "WARNING",
            "errorDescription": err.description,
        }
        if err.references:
            entry["errorReferences"] = [
                {"referenceKey": k, "referenceValue": v} for k, v in err.references
            ]
        self.errors.append(entry)

    async def on_instant_actions(self, payload: bytes) -> None:
        """Run an instant-actions message (never raises)."""
        try:
            message = _decode(payload, "instantActions")
            check_header("instantActions", message)
        except MessageRejected as err:
            self._reject(err)
            return
        for raw in message["actions"]:
            await self._instant(Action.from_message(raw))

    async def _instant(self, action: Action) -> None:
        kind, board = action.action_type, self.board
        if kind in ("startPause", "stopPause"):
            self.paused = kind == "startPause"
            if not self.paused:
                self.driver.unblock()
            board.instant(action, "FINISHED", "paused" if self.paused else "resumed")
        elif kind == "cancelOrder":
            self._cancel(action)
        elif kind == "stateRequest":
            board.instant(action, "FINISHED", "state sent")
        elif kind == "factsheetRequest":
            self.factsheet_due = True
            board.instant(action, "FINISHED", "factsheet sent")
        elif kind == "initPosition":
            status, why = await self._init_position(action)
            board.instant(action, status, why)
        else:
            board.instant(action, "FAILED", f"{kind!r} is not an action this vehicle runs")
            self._reject(MessageRejected(
                "actionError",
                f"instant action {kind!r} is not supported (see the factsheet's agvActions)",
                [("actionId", action.action_id), ("actionType", kind)],
            ))  # fmt: skip

    def _cancel(self, action: Action) -> None:
        if self._idle():
            self.board.instant(action, "FAILED", "no order to cancel")
            self._reject(MessageRejected(
                "noOrderToCancel", "cancelOrder came with no order active",
                [("actionId", action.action_id)],
            ))  # fmt: skip
            return
        self.cancelled = True
        self.board.fail_open("order cancelled")
        self._cancel_run = self.board.instant(action, "RUNNING")

    async def _init_position(self, action: Action) -> tuple[Any, str]:
        if self.work_source != "vda5050":
            return "FAILED", owner_detail(self.work_source, "initPosition")
        set_pose = getattr(self.runtime, "set_pose", None)
        if set_pose is None:
            return "FAILED", "this console's runtime cannot set the robot's pose (no set_pose)"
        p = action.parameters
        try:
            pose = Pose(float(p["x"]), float(p["y"]), float(p.get("theta", 0.0)))
        except (KeyError, TypeError, ValueError):
            return "FAILED", "initPosition needs numeric x, y and theta parameters"
        map_id = p.get("mapId", self.runtime.grid.name)
        if map_id != self.runtime.grid.name:
            return "FAILED", f"mapId {map_id!r} is not the active map {self.runtime.grid.name!r}"
        try:
            result = set_pose(pose)
            if inspect.isawaitable(result):
                await result
        except CargaError as err:  # off the map or inside a wall: the master is told why
            return "FAILED", str(err)
        return "FINISHED", f"pose set to ({pose.x:.3f}, {pose.y:.3f}, {pose.theta:.3f})"

    # -- progress ---------------------------------------------------------------------

    def _idle(self) -> bool:
        """No order in progress: every node traversed (or cancelled) and its actions done."""
        if self.order is None:
            return True
        if self._cancel_run is not None and not self._cancel_run.done:
            return False
        remaining = not self.cancelled and self.next_index < len(self.order.nodes)
        return not remaining and self.board.order_idle()

    def _at(self, node: Node, for_start: bool = False) -> bool:
        """Whether the robot's map pose is inside ``node``'s allowed deviation (the first node
        on its position alone: turning there is a leg's job)."""
        pose = self.runtime.state().pose
        if pose is None or node.position is None:
            return False
        return inside(pose, node, self.settings, position_only=for_start)

    def _reached(self, order: Order, index: int, t_s: float) -> bool:
        """Whether node ``index`` counts as traversed now (see :mod:`.traversal`)."""
        if not self._at(order.nodes[index]):
            return False
        if not stops_at(order, index):
            return True  # driven through: marked on the way
        return self.settling.settled and not self.driver.busy(t_s)

    def _traverse(self) -> None:
        """Mark the next node traversed: its incoming edge's actions end, its own are queued."""
        assert self.order is not None
        node = self.order.nodes[self.next_index]
        if self.next_index > 0:
            self.board.leave(self.order.edges[self.next_index - 1].actions)
        self.last_node_id, self.last_node_sequence_id = node.node_id, node.sequence_id
        self.next_index += 1
        self.board.trigger(node.actions)
        if self.on_traverse is not None:
            self.on_traverse(node)

    def _enter(self, order: Order) -> bool:
        """Queue the actions of the released edge the vehicle is about to drive, once."""
        edge = order.edges[self.next_index - 1]
        if edge.sequence_id in self._entered or not edge.released:
            return False
        self._entered.add(edge.sequence_id)
        self.board.trigger(edge.actions)
        return bool(edge.actions)

    async def step(self) -> bool:
        """Traverse nodes, run actions, drive the next released edge; whether an event
        happened (a state message is due at once)."""
        obs = self.runtime.observation
        t_s = obs.t_s if obs is not None else 0.0
        dt_s = 0.0 if self._last_t_s is None else max(0.0, t_s - self._last_t_s)
        self._last_t_s = t_s
        self.settling.update(obs, self.runtime.localization().map_from_odom)
        changed = self.board.step(dt_s, self.paused, self._start_action)
        order = self.order
        target: Node | None = None
        if order is not None and not self.cancelled:
            while (
                self.next_index < len(order.nodes)
                and order.nodes[self.next_index].released
                and self._reached(order, self.next_index, t_s)
                and not self.board.holds_vehicle()
            ):
                self._traverse()
                changed = True
            if self.next_index < len(order.nodes) and order.nodes[self.next_index].released:
                target = order.nodes[self.next_index]
                changed |= self._enter(order)
        hold = self.paused or self.cancelled or self.board.holds_vehicle()
        edge = order.edges[self.next_index - 1] if target and order and self.next_index else None
        speed = edge.max_speed_mps if edge is not None else None
        error = await self.driver.drive(None if hold else target, speed)
        if error is not None:
            self._reject(error)
            changed = True
        if self.driver.interrupted:
            self.paused, changed = True, True  # an operator stopped it: wait for stopPause
        if self._cancel_run is not None and not self._cancel_run.done and not self.driving:
            self._cancel_run.status, self._cancel_run.result = "FINISHED", "order cancelled"
            changed = True
        return changed | self.loads.update(self.board.runs.values())

    def _start_action(self, run: ActionRun) -> float | str:
        return pick_drop_duration(run, self.settings.pick_drop_s)

    # -- state ------------------------------------------------------------------------

    @property
    def driving(self) -> bool:
        """Whether the robot translates or turns."""
        obs = self.runtime.observation
        return obs is not None and (abs(obs.v_mps) > 0.01 or abs(obs.omega_radps) > 0.02)

    def state_message(self) -> dict[str, Any]:
        """The ``state`` message now."""
        order, rt = self.order, self.runtime
        nodes = order.nodes[self.next_index :] if order and not self.cancelled else ()
        first_edge = max(self.next_index - 1, 0)
        edges = order.edges[first_edge:] if order and not self.cancelled else ()
        nav, obs = rt.state(), rt.observation
        message: dict[str, Any] = {
            **self.headers.header("state"),
            "orderId": order.order_id if order else "",
            "orderUpdateId": order.update_id if order else 0,
            "lastNodeId": self.last_node_id,
            "lastNodeSequenceId": self.last_node_sequence_id,
            "nodeStates": [node_state(n) for n in nodes],
            "edgeStates": [
                {"edgeId": e.edge_id, "sequenceId": e.sequence_id, "released": e.released}
                for e in edges
            ],
            "driving": self.driving,
            "paused": self.paused,
            "newBaseRequest": bool(order and nodes and not nodes[0].released),
            "actionStates": self.board.states(),
            "batteryState": battery_state(obs.battery_v if obs else math.nan),
            "operatingMode": self.operating_mode(),
            "errors": self.errors + self._condition_errors(),
            "safetyState": {
                "eStop": "MANUAL" if rt.estopped else "NONE",
                "fieldViolation": nav.zone == "stop",
            },
            "loads": list(self.loads.on_board.values()),
        }
        position = self.position()
        if position is not None:
            message["agvPosition"] = position
        if obs is not None:
            message["velocity"] = velocity(obs.v_mps, obs.omega_radps)
        return message

    def note_tick(self, t_s: float, status: str, cmd_v_mps: float, cmd_omega_radps: float) -> bool:
        """Watch a tick's command for an operator's teleoperation; whether the operating mode
        changed (a state message is due).

        Outside a mission only teleoperation commands motion; the driver's own turns on the
        spot are teleoperation too and are told apart by their robot time.
        """
        moving = abs(cmd_v_mps) > 0.0 or abs(cmd_omega_radps) > 0.0
        if moving and status not in ("planning", "moving") and not self.driver.turning(t_s):
            self._manual_until_s = t_s + _MANUAL_HOLD_S
        mode: OperatingMode = "MANUAL" if t_s <= self._manual_until_s else "AUTOMATIC"
        changed, self._mode_seen = mode != self._mode_seen, mode
        return changed

    def operating_mode(self) -> OperatingMode:
        """``MANUAL`` while an operator teleoperates the robot (and ``_MANUAL_HOLD_S`` after:
        the master does not control it then), else ``AUTOMATIC``."""
        obs = self.runtime.observation
        return "MANUAL" if obs is not None and obs.t_s <= self._manual_until_s else "AUTOMATIC"

    def position(self) -> dict[str, Any] | None:
        """``agvPosition`` from the localized map pose (``None`` before the first report)."""
        nav = self.runtime.state()
        if nav.pose is None:
            return None
        est = nav.localization
        initialized = est is None or est.status != "lost"
        score = est.score if est is not None else None
        return agv_position(nav.pose, self.runtime.grid.name, initialized, score)

    def _condition_errors(self) -> list[dict[str, Any]]:
        """Errors that last as long as their cause: the robot link down, the robot lost on
        its map (it stands still until localized again: the master must know why)."""
        found: list[dict[str, Any]] = []
        if not self.runtime.link_ok:
            found.append({
                "errorType": "robotLinkError", "errorLevel": "FATAL",
                "errorDescription": "the console lost its link to the robot's controller",
                "errorHint": "check the robot's power and cable; the console reconnects by itself",
            })  # fmt: skip
        est = self.runtime.state().localization
        if est is not None and est.status == "lost":
            found.append({
                "errorType": "localizationError", "errorLevel": "WARNING",
                "errorDescription": "the robot is lost on its map and waits where it stands",
                "errorHint": "send initPosition with its pose; it drives on once localized",
            })  # fmt: skip
        return found


def _decode(payload: bytes, topic: str) -> Any:
    try:
        return json.loads(payload)
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise MessageRejected(
            "validationError", f"{topic} is not UTF-8 JSON: {err}", [("topic", topic)]
        ) from None


def _scope_in(order: Order) -> Any:
    node_ids = {a.action_id for n in order.nodes for a in n.actions}

    def scope(action: Action) -> Scope:
        return "node" if action.action_id in node_ids else "edge"

    return scope
