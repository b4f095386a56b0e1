"""Contacts: what stopped the robot although its sonars saw nothing (a bumper/stall event).

A P3-DX's sonar ring sits about 0.25 m above the floor, so a low pallet or a dropped box is
felt only when the robot runs into it: a motor stalls (the SIP's stall bits, set by the
simulator on a collision too), or, on a robot without them, the wheels do not turn although
the drive is commanded. Like Nav2's bumper/collision handling, the navigator then stops
pushing, marks a box of cells just ahead of the footprint in the direction it was driving,
backs off along its trail and replans with those cells occupied; a contact is kept for
``NavigatorConfig.contact_keep_s`` and then forgotten (the thing may have been moved).

A *hold* is marked the same way: the collision monitor stopped the robot twice at the same
place, facing the same way (:meth:`ContactMemory.stopped`), so a plan through there is held
again; the plans go round it, and only the last fallbacks try the gap again. A person who
stood twice in the same doorway closes it the same way, for the keep time (a detour, not a
failure: those fallbacks still find the gap).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from core.geometry import Pose, angle_diff
from core.maps.grid import OCCUPIED, OccupancyGrid
from core.messages import DriveCommand, Observation
from core.robot import RobotModel

#: A command at least this fast (m/s, forward or reverse) counts as driving into something.
PUSH_MPS = 0.05
#: Without a stall bit: the robot counts as not moving below this measured speed (m/s) ...
STILL_MPS = 0.01
#: ... for this long while commanded (s); a start from rest reaches 0.01 m/s within a cycle
#: or two at the P3-DX's 0.3 m/s² (the plant's lag included), so this is no false contact.
STILL_S = 1.0
#: The marked box starts this far inside the footprint's front (the contact point is on it) ...
OVERLAP_M = 0.05
#: ... and reaches this far beyond it: what was felt is at least a few centimetres deep.
DEPTH_M = 0.25
#: The box reaches this far beyond the footprint on either side (the touch may be off-centre
#: and the object wider than the robot; the plan's inflation then keeps the robot off it).
SIDE_M = 0.15
#: A stall this soon after a contact is the same push (the wheels' lag carries the robot on
#: into it for a cycle or two after the stop), not a new contact.
SAME_PUSH_S = 0.5
#: A robot the collision monitor held for ``stop_replan_s`` within this distance (m) ...
REPEAT_STOP_M = 0.4
#: ... and this heading (rad) of where it was held before, facing the same way, meets the same
#: obstacle again: the plan runs through a gap the monitor will not let it pass.
REPEAT_STOP_RAD = math.radians(45.0)


@dataclass(frozen=True, slots=True)
class Contact:
    """One felt obstacle (or hold): where the footprint touched it and the cells marked for it.

    Args:
        x_m, y_m: the touch point (the footprint's front, or rear when reversing), map frame.
        t_s: robot time of the contact.
        until_s: robot time it is forgotten.
        cells: (N, 2) int (iy, ix) indices of the marked cells on the navigation grid.
        felt: a contact (a stall); ``False``: a repeated hold of the collision monitor (see
            :meth:`ContactMemory.stopped`), which the last fallback plans leave out.
    """

    x_m: float
    y_m: float
    t_s: float
    until_s: float
    cells: NDArray[np.intp]
    felt: bool = True

    @property
    def detail(self) -> str:
        """The operator's line for it."""
        if not self.felt:
            return f"held twice by an obstacle ahead at ({self.x_m:.2f}, {self.y_m:.2f})"
        return f"contact ahead at ({self.x_m:.2f}, {self.y_m:.2f})"


class ContactMemory:
    """Detects contacts from the robot's reports and keeps them for a bounded time.

    Args:
        grid: the navigation map (the marked cells are its cells).
        model: the robot (its footprint's radius).
    """

    def __init__(self, grid: OccupancyGrid, model: RobotModel) -> None:
        self.grid, self.model = grid, model
        self.contacts: list[Contact] = []
        self._sent = DriveCommand()  # the latest command the navigator sent
        self._still_since: float | None = None  # commanded but not moving since (robot time)
        self.now_s = 0.0  # robot time of the latest report
        #: (robot time, map pose) where the collision monitor held the robot (see stopped())
        self.stops: list[tuple[float, Pose]] = []

    def sent(self, cmd: DriveCommand) -> None:
        """Note the command sent this cycle (the next report says what came of it)."""
        self._sent = cmd

    def felt(self, obs: Observation, keep_s: float) -> Contact | None:
        """A contact if ``obs`` shows the robot pushing against something (stalled, or not
        moving for ``STILL_S`` although driven) while the last command drove it; recorded
        for ``keep_s``. A stall with no drive command (standing, turning on the spot) is none.
        """
        v, self.now_s = self._sent.v_mps, obs.t_s
        if abs(v) < PUSH_MPS:
            self._still_since = None
            return None
        if abs(obs.v_mps) >= STILL_MPS:
            self._still_since = None
        elif self._still_since is None:
            self._still_since = obs.t_s
        still = self._still_since is not None and obs.t_s - self._still_since >= STILL_S
        if not (obs.stalled or still):
            return None
        felt = [c for c in self.contacts if c.felt]
        if felt and obs.t_s - felt[-1].t_s < SAME_PUSH_S:
            return None
        self._still_since, self._sent = None, DriveCommand()
        contact = self._record(obs, math.copysign(1.0, v), keep_s)
        self.contacts.append(contact)
        return contact

    def stopped(self, obs: Observation, keep_s: float) -> Contact | None:
        """The collision monitor held the robot at ``obs.pose`` (``stop_replan_s`` standing
        before an echo): a :class:`Contact` (not felt) when it was held within
        ``REPEAT_STOP_M`` and ``REPEAT_STOP_RAD`` of here in the last ``keep_s``, else ``None``.

        A plan through a gap that the monitor's stop distance does not let the robot pass
        (an unmapped box half across a door) is planned again and again: the echoes marked
        on the obstacle layer leave the gap just wide enough for the planner's inflation.
        Held twice at the same place, the way ahead is marked closed like a contact and the
        next plans go round it (the last fallbacks leave it out). The band lies ahead of the
        robot (the monitor holds it driving forward), and only a robot that then backs off
        plans clear of it: a plan's start keeps its surroundings free (:meth:`mark`)."""
        p = obs.pose
        self.stops = [(t, q) for t, q in self.stops if obs.t_s - t < keep_s]
        again = any(
            math.hypot(q.x - p.x, q.y - p.y) <= REPEAT_STOP_M
            and abs(angle_diff(q.theta, p.theta)) <= REPEAT_STOP_RAD
            for _, q in self.stops
        )
        self.stops.append((obs.t_s, p))
        if not again:
            return None
        self.stops = []  # the next hold starts a new count
        contact = self._record(obs, 1.0, keep_s, felt=False)
        self.contacts.append(contact)
        return contact

    def forget_stops(self) -> None:
        """Forget the single holds counted so far (after a set pose their poses lie in another
        frame); marked holds stay until their keep time, like contacts."""
        self.stops = []

    def _record(self, obs: Observation, sign: float, keep_s: float, felt: bool = True) -> Contact:
        """The contact (``felt``; else a hold) of a robot at ``obs.pose`` driving forward
        (``sign`` 1) or back (-1)."""
        p, r, g = obs.pose, self.model.radius_m, self.grid
        ux, uy = sign * math.cos(p.theta), sign * math.sin(p.theta)
        near, far, half = r - OVERLAP_M, r + DEPTH_M, r + SIDE_M
        reach = math.hypot(far, half)
        ix0, iy0 = g.world_to_cell(p.x - reach, p.y - reach)
        ix1, iy1 = g.world_to_cell(p.x + reach, p.y + reach)
        ix0, iy0 = max(ix0, 0), max(iy0, 0)
        ix1, iy1 = min(ix1, g.shape[1] - 1), min(iy1, g.shape[0] - 1)
        iy, ix = np.mgrid[iy0 : iy1 + 1, ix0 : ix1 + 1]
        # cell centres in the travel frame: along (ahead) and across
        cx = g.origin_xy[0] + (ix + 0.5) * g.resolution_m - p.x
        cy = g.origin_xy[1] + (iy + 0.5) * g.resolution_m - p.y
        along, across = cx * ux + cy * uy, -cx * uy + cy * ux
        inside = (along >= near) & (along <= far) & (np.abs(across) <= half)
        cells = np.stack([iy[inside], ix[inside]], axis=1).astype(np.intp)
        return Contact(p.x + r * ux, p.y + r * uy, obs.t_s, obs.t_s + keep_s, cells, felt)

    def active(self, t_s: float) -> list[Contact]:
        """The contacts not yet forgotten at robot time ``t_s`` (older ones are dropped)."""
        self.contacts = [c for c in self.contacts if c.until_s > t_s]
        return self.contacts

    def holding(self, t_s: float | None = None) -> bool:
        """Whether a repeated hold (:meth:`stopped`) is marked at ``t_s`` (``None``: now)."""
        return any(not c.felt for c in self.active(self.now_s if t_s is None else t_s))

    def mark(
        self,
        grid: OccupancyGrid,
        t_s: float | None = None,
        clear_of: Pose | None = None,
        clear_m: float = 0.0,
        holds: bool = True,
    ) -> OccupancyGrid:
        """``grid`` (the navigation map's shape) with the contacts active at ``t_s`` (``None``:
        the latest report's time) occupied, except within ``clear_m`` of ``clear_of``; with
        ``holds`` false only the felt ones (not the repeated holds of :meth:`stopped`).

        The plan's start is kept clear that way: where the robot stands now is free by
        definition, and a contact felt there (one it did not back off from, e.g. while it
        turned at a station) must not make every plan from there fail as a start in an
        obstacle."""
        now_s = self.now_s if t_s is None else t_s
        contacts = [c for c in self.active(now_s) if c.felt or holds]
        if not contacts:
            return grid
        cells = grid.cells.copy()
        for c in contacts:
            rows, cols = c.cells[:, 0], c.cells[:, 1]
            if clear_of is not None and clear_m > 0:
                x0, y0 = grid.origin_xy
                res = grid.resolution_m
                dx = x0 + (cols + 0.5) * res - clear_of.x
                dy = y0 + (rows + 0.5) * res - clear_of.y
                keep = np.hypot(dx, dy) > clear_m
                rows, cols = rows[keep], cols[keep]
            cells[rows, cols] = OCCUPIED
        return grid.with_cells(cells)
