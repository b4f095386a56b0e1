"""The per-client live view sends only what changed; the server-side input checks; the arrow
of a picked pose. No viser server: the GUI is a recording stand-in."""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from core.errors import InvalidParameter, OutOfMap
from core.geometry import Pose
from core.nav.navigator import NavState
from web.inputs import checked_choice, checked_number, pose_of
from web.live import PLOT_EVERY_S, LiveState, LiveView, jobs_table, status_text
from web.picking import arrow_segments


class _Handle:
    """A GUI handle that counts what is sent to it."""

    def __init__(self, **props: Any) -> None:
        self.sent: list[tuple[str, Any]] = []
        self.__dict__.update(props)

    def __setattr__(self, name: str, value: Any) -> None:
        if name in ("content", "data"):
            self.sent.append((name, value))
        object.__setattr__(self, name, value)


class _Gui:
    """Just enough of viser's GuiApi for :class:`LiveView`."""

    def add_markdown(self, content: str) -> _Handle:
        return _Handle(content=content)

    def add_uplot(self, data: Any, *_: Any, **__: Any) -> _Handle:
        return _Handle(data=data)

    @contextlib.contextmanager
    def add_folder(self, *_: Any, **__: Any) -> Iterator[_Handle]:
        yield _Handle()


def _state(status: str = "idle", x_m: float = 1.0) -> NavState:
    return NavState(
        status=status,  # type: ignore[arg-type]
        reason="",
        mode="goal" if status == "moving" else "none",
        t_s=0.0,
        ref_t_s=0.0,
        pose=Pose(x_m, 2.0, 0.0),
        goal=None,
        reference=None,
        error_m=0.01,
        zone="clear",
        replans=0,
        planner="astar",
        controller="pid",
        path=None,
    )


def test_a_client_is_sent_only_what_changed(monkeypatch: pytest.MonkeyPatch) -> None:
    clock = [100.0]
    monkeypatch.setattr("web.live.time.monotonic", lambda: clock[0])
    live = LiveState()
    view = LiveView(_Gui(), live)  # type: ignore[arg-type]
    status = view.add_status()
    view.add_plots()
    view.add_jobs()
    for plot in (view.error_plot, view.wheel_plot):
        plot.sent.clear()  # type: ignore[union-attr]
    status.sent.clear()  # type: ignore[attr-defined]

    for tick in range(40):  # 40 ticks of one standing robot, 20 ms apart
        clock[0] += 0.02
        live.tick(_state(), tick * 0.02, (0.0, 0.0), False, True, None)
        view.refresh()
    assert len(status.sent) == 1  # type: ignore[attr-defined]  # the text changed once
    wheel_sends = len(view.wheel_plot.sent)  # type: ignore[union-attr]
    # 0.8 s of ticks: the plots at most every PLOT_EVERY_S, never per tick
    assert wheel_sends == math.floor(0.8 / PLOT_EVERY_S)
    assert view.error_plot.sent == []  # type: ignore[union-attr]  # no mission: no error samples
    view.refresh()
    assert len(status.sent) == 1 and len(view.wheel_plot.sent) == wheel_sends  # type: ignore


def test_the_status_says_estop_link_pose_and_mission() -> None:
    text = status_text(_state("moving", 1.234), estopped=True, link_ok=False, v=(0.5, -0.25))
    lines = text.split("  \n")
    assert lines[0] == "**robot link lost**" and lines[1].startswith("**EMERGENCY STOP**")
    assert lines[2] == "**moving**"
    assert lines[3] == "pose (1.23, 2.00) m, 0° · v 0.50 m/s · ω -0.25 rad/s"
    assert lines[4].startswith("astar + pid · error 0.010 m")
    assert jobs_table(None) == "_no jobs service_" and jobs_table([]) == "_no jobs_"
    assert jobs_table([{"id": 1, "state": "done"}]).splitlines()[2] == "| 1 | done |"


def test_choices_and_numbers_are_checked_against_the_catalogue_and_their_bounds() -> None:
    assert checked_choice("astar", ("astar", "rrt"), "planner") == "astar"
    with pytest.raises(InvalidParameter, match=r"planner 'evil' is not one of astar, rrt"):
        checked_choice("evil", ("astar", "rrt"), "planner")
    radius = _Handle(value=50.0, min=0.1, max=20.0)
    with pytest.raises(InvalidParameter, match=r"radius must be ≥ 0.1 and ≤ 20; got 50"):
        checked_number(radius, "radius")  # type: ignore[arg-type]
    with pytest.raises(InvalidParameter, match="finite"):
        checked_number(_Handle(value=math.inf, min=None, max=None), "x")  # type: ignore[arg-type]
    assert checked_number(_Handle(value=-3.0, min=None, max=2.0), "x") == -3.0  # type: ignore
    x, y, deg = _Handle(value=math.nan), _Handle(value=0.0), _Handle(value=0.0, min=-1, max=1)
    with pytest.raises(OutOfMap, match="goal x"):
        pose_of(x, y, deg, "goal")  # type: ignore[arg-type]


def test_the_pick_arrow_points_along_x_with_a_symmetric_head() -> None:
    arrow = arrow_segments(0.45, 0.1, 0.05)
    assert arrow.shape == (3, 2, 3) and np.all(arrow[..., 2] == np.float32(0.05))
    assert np.allclose(arrow[0], [[0, 0, 0.05], [0.45, 0, 0.05]])
    assert np.allclose(arrow[1, 1, :2], (0.35, 0.1)) and np.allclose(arrow[2, 1, :2], (0.35, -0.1))
