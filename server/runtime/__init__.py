"""The console's live runtime: one asyncio task owns the navigator and the robot.

* :mod:`server.runtime.requests`: what callers may ask (:class:`GoTo`, :class:`Stop`, …);
* :mod:`server.runtime.loop`: :class:`Runtime`, the loop that applies them, steps the
  navigator once per robot report, and keeps a watchdog;
* :mod:`server.runtime.planning`: planning in a worker, cancellable, every failure reported
  (one-off plans, :class:`PlanQuery`, in workers of their own);
* :mod:`server.runtime.runs`: mission run logs written off the loop;
* :mod:`server.runtime.telemetry`: the typed telemetry messages and their wire form;
* :mod:`server.runtime.options`: :class:`RuntimeOptions`.
"""

from server.runtime.loop import Runtime
from server.runtime.options import RuntimeOptions
from server.runtime.planning import (
    PLAN_SLOTS,
    PlannerFailed,
    PlanQuery,
    PlanSlotsBusy,
    warm_up_planners,
)
from server.runtime.requests import (
    Cancel,
    EStop,
    Follow,
    GoTo,
    LocalizerFactory,
    Request,
    Reset,
    SetMap,
    SetPose,
    Stop,
    Teleop,
)
from server.runtime.telemetry import (
    Belief,
    CommandSent,
    EventMessage,
    TelemetryMessage,
    TickMessage,
    from_wire,
    to_wire,
)

__all__ = [
    "PLAN_SLOTS",
    "Belief",
    "Cancel",
    "CommandSent",
    "EStop",
    "EventMessage",
    "Follow",
    "GoTo",
    "LocalizerFactory",
    "PlanQuery",
    "PlanSlotsBusy",
    "PlannerFailed",
    "Request",
    "Reset",
    "Runtime",
    "RuntimeOptions",
    "SetMap",
    "SetPose",
    "Stop",
    "Teleop",
    "TelemetryMessage",
    "TickMessage",
    "from_wire",
    "to_wire",
    "warm_up_planners",
]
