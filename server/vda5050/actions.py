"""Action states of an order (VDA 5050 2.1 §6.8, §6.11): WAITING → INITIALIZING → RUNNING →
FINISHED or FAILED, node actions started in list order under their blocking types.

Blocking types: ``NONE`` runs beside anything and while driving; ``SOFT`` runs beside other
actions but holds the vehicle; ``HARD`` waits for the running actions, runs alone and holds the
vehicle. Pure: the clock is robot seconds handed to :meth:`ActionBoard.step`.

Edge actions (2.1 §6.7: active only while the vehicle is on their edge) are queued when the
vehicle enters the edge, after the actions of the node it leaves; a ``SOFT`` or ``HARD`` one
runs to its end before the vehicle drives on, a ``NONE`` one runs while it drives. Leaving the
edge (its end node traversed) ends them: FINISHED if they ran, FAILED if they never started.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any, Literal

from server.vda5050.order import Action

ActionStatus = Literal["WAITING", "INITIALIZING", "RUNNING", "FINISHED", "FAILED"]
Scope = Literal["instant", "node", "edge"]
_DONE: frozenset[str] = frozenset({"FINISHED", "FAILED"})

#: What starting an action gives: its duration in robot seconds, or why it failed.
Starter = Callable[["ActionRun"], "float | str"]


@dataclass
class ActionRun:
    """One action's progress.

    Args:
        action: the action as ordered.
        scope: where it came from.
        status: its VDA 5050 ``actionStatus``.
        result: ``resultDescription`` once it ended.
        duration_s: robot seconds it runs once RUNNING.
        elapsed_s: robot seconds it has run (a pause freezes it).
    """

    action: Action
    scope: Scope
    status: ActionStatus = "WAITING"
    result: str = ""
    duration_s: float = 0.0
    elapsed_s: float = 0.0

    @property
    def done(self) -> bool:
        """FINISHED or FAILED."""
        return self.status in _DONE

    def to_state(self) -> dict[str, Any]:
        """The ``actionState`` object."""
        state: dict[str, Any] = {
            "actionId": self.action.action_id,
            "actionType": self.action.action_type,
            "actionStatus": self.status,
        }
        if self.result:
            state["resultDescription"] = self.result
        return state


class ActionBoard:
    """Every action state of the current order, plus the instant actions since it."""

    def __init__(self) -> None:
        self.runs: dict[str, ActionRun] = {}
        self._queue: deque[ActionRun] = deque()
        self._running: list[ActionRun] = []

    def reset(self, actions: Iterable[Action], scope_of: Callable[[Action], Scope]) -> None:
        """A new order: forget everything, list its actions WAITING."""
        self.runs = {a.action_id: ActionRun(a, scope_of(a)) for a in actions}
        self._queue.clear()
        self._running.clear()

    def extend(self, actions: Iterable[Action], scope_of: Callable[[Action], Scope]) -> None:
        """An order update: list its new actions WAITING (known ids are kept as they are)."""
        for a in actions:
            self.runs.setdefault(a.action_id, ActionRun(a, scope_of(a)))

    def instant(self, action: Action, status: ActionStatus, result: str = "") -> ActionRun:
        """Record an instant action in ``status`` (instant actions may start anywhere)."""
        run = ActionRun(action, "instant", status, result)
        self.runs[action.action_id] = run
        return run

    def trigger(self, actions: Iterable[Action]) -> None:
        """Queue actions whose node was traversed; :meth:`step` starts them in turn."""
        for a in actions:
            run = self.runs.get(a.action_id)
            if run is not None and run.status == "WAITING":
                self._queue.append(run)

    def step(self, dt_s: float, paused: bool, start: Starter) -> bool:
        """Advance running actions by ``dt_s`` robot seconds and start queued ones.

        Returns:
            whether any action state changed (a state message is due).
        """
        changed = False
        for run in list(self._running):
            if run.status == "INITIALIZING":
                run.status, changed = "RUNNING", True
            elif not paused:
                run.elapsed_s += dt_s
            if run.elapsed_s >= run.duration_s and run.status == "RUNNING":
                run.status, changed = "FINISHED", True
                run.result = run.result or f"{run.action.action_type} done"
            if run.done:
                self._running.remove(run)
        while self._queue and not paused:
            run = self._queue[0]
            hard_running = any(r.action.blocking_type == "HARD" for r in self._running)
            if hard_running or (run.action.blocking_type == "HARD" and self._running):
                break
            self._queue.popleft()
            outcome = start(run)
            changed = True
            if isinstance(outcome, str):
                run.status, run.result = "FAILED", outcome
                continue
            run.status, run.duration_s = "INITIALIZING", outcome
            self._running.append(run)
        return changed

    def leave(self, actions: Iterable[Action]) -> bool:
        """The vehicle left the edge of ``actions``: end them; whether any state changed."""
        changed = False
        for a in actions:
            run = self.runs.get(a.action_id)
            if run is None or run.done:
                continue
            if run.status == "WAITING":
                run.status = "FAILED"
                run.result = "the vehicle left the edge before the action could start"
            else:
                run.status = "FINISHED"
                run.result = run.result or f"{a.action_type} ended: the vehicle left the edge"
            self._queue = deque(r for r in self._queue if r is not run)
            self._running = [r for r in self._running if r is not run]
            changed = True
        return changed

    def holds_vehicle(self) -> bool:
        """Whether a queued action, or a running SOFT or HARD one, keeps the vehicle still."""
        if self._queue:
            return True
        return any(r.action.blocking_type != "NONE" for r in self._running)

    def order_idle(self) -> bool:
        """Every order action FINISHED or FAILED (running instant actions do not count)."""
        return all(r.done for r in self.runs.values() if r.scope != "instant")

    def fail_open(self, why: str) -> bool:
        """Fail every order action not yet done (a cancelled order); whether any changed."""
        changed = False
        for run in self.runs.values():
            if run.scope != "instant" and not run.done:
                run.status, run.result, changed = "FAILED", why, True
        self._queue.clear()
        self._running = [r for r in self._running if not r.done]
        return changed

    def states(self) -> list[dict[str, Any]]:
        """``actionStates``, in the order the actions came."""
        return [r.to_state() for r in self.runs.values()]


def pick_drop_duration(run: ActionRun, default_s: float) -> float | str:
    """Robot seconds a ``pick`` or ``drop`` runs, or why ``run`` cannot run at all.

    The ``duration`` parameter wins over ``default_s``; a non-blocking edge action without
    one lasts as long as the vehicle is on its edge (it ends when the edge is left).
    """
    kind = run.action.action_type
    if kind not in ("pick", "drop"):
        return f"{kind!r} cannot run as a {run.scope} action"
    duration = run.action.parameters.get("duration")
    if duration is None:
        on_edge = run.scope == "edge" and run.action.blocking_type == "NONE"
        return math.inf if on_edge else default_s
    try:
        return max(0.0, float(duration))
    except (TypeError, ValueError):
        return f"{kind}: duration must be a number of seconds; got {duration!r}"


class Loads:
    """What the vehicle carries: on with each FINISHED ``pick``, off with each ``drop``."""

    def __init__(self) -> None:
        self.on_board: dict[str, dict[str, str]] = {}
        self._seen: set[str] = set()

    def update(self, runs: Iterable[ActionRun]) -> bool:
        """Take the pick and drop actions that finished since the last call; whether the
        loads changed."""
        changed = False
        for run in runs:
            kind, aid = run.action.action_type, run.action.action_id
            if run.status != "FINISHED" or kind not in ("pick", "drop") or aid in self._seen:
                continue
            self._seen.add(aid)
            params = run.action.parameters
            load_id = str(params.get("loadId", "load"))
            if kind == "pick":
                load = {"loadId": load_id}
                if "loadType" in params:
                    load["loadType"] = str(params["loadType"])
                self.on_board[load_id] = load
            else:
                self.on_board.pop(load_id, None)
            changed = True
        return changed
