"""The live state every client's panel shows: the status text, the plots and the jobs table.

Each client has its own GUI, so the same state is shown through one set of handles per
client. :class:`LiveState` makes the text and the plot columns once per tick; each client's
:class:`LiveView` is sent only what changed since that client last got it, and new plot
data at most every :data:`PLOT_EVERY_S` seconds, so a tick costs a few comparisons per
client and nothing is resent that a client already shows.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence

import numpy as np
import viser
import viser.uplot
from numpy.typing import NDArray

from core.nav.navigator import NavState
from web.series import RollingSeries
from web.vda5050_view import status_markdown

#: The plots are resent at most this often (wall seconds): 4 Hz reads as live.
PLOT_EVERY_S = 0.25
WAITING = "**Status:** waiting for the robot"
NO_JOBS_SERVICE = "_no jobs service_"

Columns = tuple[NDArray[np.float64], ...]


def status_text(
    state: NavState,
    estopped: bool,
    link_ok: bool,
    v: tuple[float, float] | None,
) -> str:
    """The status markdown: mission status and reason, e-stop and link, pose and speeds."""
    lines = [f"**{state.status}**" + (f": {state.reason}" if state.reason else "")]
    if estopped:
        lines.insert(0, "**EMERGENCY STOP** (press Reset)")
    if not link_ok:
        lines.insert(0, "**robot link lost**")
    pose = state.pose
    if pose is not None:
        lines.append(
            f"pose ({pose.x:.2f}, {pose.y:.2f}) m, {math.degrees(pose.theta):.0f}°"
            + (f" · v {v[0]:.2f} m/s · ω {v[1]:.2f} rad/s" if v else "")
        )
    if state.status in ("planning", "moving"):
        lines.append(
            f"{state.planner} + {state.controller} · error {state.error_m:.3f} m · "
            f"zone {state.zone} · replans {state.replans}"
        )
    return "  \n".join(lines)


def jobs_table(rows: Sequence[Mapping[str, object]] | None) -> str:
    """The jobs as a markdown table (None: the console has no jobs service)."""
    if rows is None:
        return NO_JOBS_SERVICE
    if not rows:
        return "_no jobs_"
    wanted = ("id", "state", "status", "pickup", "dropoff", "from", "to", "robot", "reason")
    cols = [c for c in wanted if c in rows[0]] or list(rows[0])[:4]
    head = "| " + " | ".join(cols) + " |\n|" + "---|" * len(cols) + "\n"
    body = "\n".join("| " + " | ".join(str(r.get(c, "")) for c in cols) + " |" for r in rows[:20])
    return head + body


def resting(columns: int) -> Columns:
    """Two samples at rest (t = 0 and 1 s, every value 0): a plot's first data.

    viser 1.1.1's uPlot never draws a line in a client that first saw empty arrays
    (measured), so a plot starts from these.
    """
    return (np.array([0.0, 1.0]), *(np.zeros(2) for _ in range(columns)))


class LiveState:
    """What every panel shows, made once per tick.

    Args:
        plot_window_s: robot time shown in the plots.
    """

    def __init__(self, plot_window_s: float = 60.0) -> None:
        self.error_series = RollingSeries(1, plot_window_s)
        self.wheel_series = RollingSeries(2, plot_window_s)
        self.status = WAITING
        self.jobs = NO_JOBS_SERVICE
        self.vda5050 = status_markdown(None)
        self.error_data: Columns = resting(1)
        self.wheel_data: Columns = resting(2)
        #: Bumped each time new columns of that plot are made.
        self.error_version = self.wheel_version = 0
        self._last_plot_wall = -math.inf
        # samples added to each series, and how many there were when it was last plotted
        self._error_added = self._error_plotted = 0
        self._wheel_added = self._wheel_plotted = 0

    def tick(
        self,
        state: NavState,
        t_s: float,
        wheels: tuple[float, float] | None,
        estopped: bool,
        link_ok: bool,
        v: tuple[float, float] | None,
    ) -> None:
        """Take one tick's state: the status text now, plot columns at most every
        :data:`PLOT_EVERY_S`."""
        self.status = status_text(state, estopped, link_ok, v)
        if state.status == "moving":
            self.error_series.add(t_s, state.error_m)
            self._error_added += 1
        if wheels is not None:
            self.wheel_series.add(t_s, *wheels)
            self._wheel_added += 1
        now = time.monotonic()
        if now - self._last_plot_wall < PLOT_EVERY_S:
            return
        self._last_plot_wall = now
        # a plot is made again only when samples came since it was last made
        if len(self.error_series) >= 2 and self._error_added != self._error_plotted:
            self._error_plotted = self._error_added
            self.error_data = self.error_series.data()
            self.error_version += 1
        if len(self.wheel_series) >= 2 and self._wheel_added != self._wheel_plotted:
            self._wheel_plotted = self._wheel_added
            self.wheel_data = self.wheel_series.data()
            self.wheel_version += 1

    def set_jobs(self, rows: Sequence[Mapping[str, object]] | None) -> None:
        """Take a new jobs listing (None: the console has no jobs service)."""
        self.jobs = jobs_table(rows)


class LiveView:
    """One client's read-only handles of the live state (none of them is an input)."""

    def __init__(self, gui: viser.GuiApi, live: LiveState) -> None:
        self._gui = gui
        self._live = live
        self.status: viser.GuiMarkdownHandle | None = None
        self.error_plot: viser.GuiUplotHandle | None = None
        self.wheel_plot: viser.GuiUplotHandle | None = None
        self.jobs: viser.GuiMarkdownHandle | None = None
        self.vda5050: viser.GuiMarkdownHandle | None = None
        self._sent_status = self._sent_jobs = self._sent_vda5050 = ""
        self._sent_error = self._sent_wheel = -1

    def add_status(self) -> viser.GuiMarkdownHandle:
        """The status text, at the current state."""
        self.status = self._gui.add_markdown(self._live.status)
        self._sent_status = self._live.status
        return self.status

    def add_vda5050(self) -> viser.GuiMarkdownHandle:
        """The VDA 5050 link and order line, at the current state."""
        self.vda5050 = self._gui.add_markdown(self._live.vda5050)
        self._sent_vda5050 = self._live.vda5050
        return self.vda5050

    def add_plots(self) -> viser.GuiFolderHandle:
        """The error and wheel-speed plots in a folder, at the current data."""
        gui, live = self._gui, self._live
        x_scale = {"x": viser.uplot.Scale(time=False, auto=True)}
        with gui.add_folder("Plots") as folder:
            self.error_plot = gui.add_uplot(
                live.error_data,
                (
                    viser.uplot.Series(label="t (s)"),
                    viser.uplot.Series(label="error (m)", stroke="#d9480f", width=2),
                ),
                title="position error",
                scales=x_scale,
                aspect=2.0,
            )
            self.wheel_plot = gui.add_uplot(
                live.wheel_data,
                (
                    viser.uplot.Series(label="t (s)"),
                    viser.uplot.Series(label="left (m/s)", stroke="#1c7ed6", width=2),
                    viser.uplot.Series(label="right (m/s)", stroke="#37b24d", width=2),
                ),
                title="wheel speeds",
                scales=x_scale,
                aspect=2.0,
            )
        self._sent_error, self._sent_wheel = live.error_version, live.wheel_version
        return folder

    def add_jobs(self) -> viser.GuiFolderHandle:
        """The jobs table in a folder."""
        with self._gui.add_folder("Jobs", expand_by_default=False) as folder:
            self.jobs = self._gui.add_markdown(self._live.jobs)
        self._sent_jobs = self._live.jobs
        return folder

    def refresh(self) -> None:
        """Send this client what changed since it last got the live state."""
        live = self._live
        if self.status is not None and live.status != self._sent_status:
            self._sent_status = live.status
            self.status.content = live.status
        if self.vda5050 is not None and live.vda5050 != self._sent_vda5050:
            self._sent_vda5050 = live.vda5050
            self.vda5050.content = live.vda5050
        if self.jobs is not None and live.jobs != self._sent_jobs:
            self._sent_jobs = live.jobs
            self.jobs.content = live.jobs
        if self.error_plot is not None and live.error_version != self._sent_error:
            self._sent_error = live.error_version
            self.error_plot.data = live.error_data
        if self.wheel_plot is not None and live.wheel_version != self._sent_wheel:
            self._sent_wheel = live.wheel_version
            self.wheel_plot.data = live.wheel_data
