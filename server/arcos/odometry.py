"""ARIA's reading of SIP positions: 15-bit x/y deltas with wrap, heading deltas normalized.

Rules (arcos-protocol.md §7.1, AriaCoda ``src/ArRobot.cpp`` processMotorPacket): x and y are
masked to 15 bits and a per-SIP change beyond ±4096 units is a wrap (±32768); the heading
change is taken in units, converted and added with angle normalization. The first SIP only
fixes the reference: the reported pose continues from where it was (0, 0, 0 at first).
"""

from __future__ import annotations

from core.geometry import Pose, wrap_angle
from server.arcos.params import POS_MASK, POS_MODULUS, POS_WRAP_THRESHOLD, ArcosParams


def unwrap_delta(new: int, old: int) -> int:
    """The change between two 15-bit positions, taking jumps beyond ±4096 for a wrap."""
    d = (new & POS_MASK) - (old & POS_MASK)
    if d > POS_WRAP_THRESHOLD:
        d -= POS_MODULUS
    elif d < -POS_WRAP_THRESHOLD:
        d += POS_MODULUS
    return d


class OdometryTracker:
    """Accumulates SIP poses into an unwrapped encoder pose and a continuous global pose."""

    def __init__(self, params: ArcosParams) -> None:
        self.params = params
        self._last: tuple[int, int, int] | None = None
        self._x_units = 0
        self._y_units = 0
        self._th = 0.0
        self.encoder_pose = Pose()
        self.pose = Pose()
        self._anchor_enc = Pose()
        self._anchor_global = Pose()

    def rebase(self, params: ArcosParams | None = None) -> None:
        """A new connection: the next SIP becomes the reference; the global pose carries on."""
        if params is not None:
            self.params = params
        self._last = None

    def update(self, x: int, y: int, th: int) -> Pose:
        """Take one SIP's raw x, y, θ; return the global (ARIA ``getPose``) pose."""
        p = self.params
        if self._last is None:
            self._x_units, self._y_units = x & POS_MASK, y & POS_MASK
            self._th = wrap_angle(p.angle_rad(th))
            self.encoder_pose = Pose(p.dist_m(self._x_units), p.dist_m(self._y_units), self._th)
            self._anchor_enc, self._anchor_global = self.encoder_pose, self.pose
        else:
            lx, ly, lth = self._last
            self._x_units += unwrap_delta(x, lx)
            self._y_units += unwrap_delta(y, ly)
            self._th = wrap_angle(self._th + p.angle_rad(th - lth))
            self.encoder_pose = Pose(p.dist_m(self._x_units), p.dist_m(self._y_units), self._th)
            self.pose = self._anchor_global.compose(self.encoder_pose.relative_to(self._anchor_enc))
        self._last = (x, y, th)
        return self.pose
