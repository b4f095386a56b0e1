"""The localization role: where the robot is on the map, from what a real robot reports.

A :class:`Localizer` turns each odometric :class:`~core.messages.Observation` (the pose the
encoders integrate, in the *odom* frame) into the same report with the pose on the *map*.
As in ROS (REP 105), the odometric chain is never edited: a correction moves the
``map_from_odom`` frame, so the pose the navigator sees is ``map_from_odom ⊕ odom``.

Implementations read only the observation (odometry and sonar ranges), never the
simulator's true pose or true world.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Literal, Protocol

import numpy as np
from numpy.typing import NDArray

from core.geometry import Pose
from core.messages import Observation

#: ``localized``: the estimate is trusted; ``uncertain``: the sonars disagree with the map or the
#: cloud is wide, the robot may drive on with care; ``lost``: the robot must stop.
LocalizationStatus = Literal["localized", "uncertain", "lost"]

#: A 3 × 3 covariance of (x m, y m, θ rad), row by row.
Covariance = tuple[
    tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]
]


@dataclass(frozen=True, slots=True)
class PoseSpread:
    """How uncertain a pose given by an operator is (standard deviations)."""

    xy_m: float = 0.25
    theta_rad: float = math.radians(15.0)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.xy_m) and self.xy_m >= 0):
            raise ValueError(f"spread xy_m must be a number ≥ 0; got {self.xy_m}")
        if not (math.isfinite(self.theta_rad) and self.theta_rad >= 0):
            raise ValueError(f"spread theta_rad must be a number ≥ 0; got {self.theta_rad}")


def diagonal_covariance(xy_m: float, theta_rad: float) -> Covariance:
    """The covariance of independent x, y (σ = ``xy_m``) and θ (σ = ``theta_rad``)."""
    v, w = xy_m * xy_m, theta_rad * theta_rad
    return ((v, 0.0, 0.0), (0.0, v, 0.0), (0.0, 0.0, w))


@dataclass(frozen=True, slots=True)
class PoseEstimate:
    """The localizer's belief at one report.

    Args:
        t_s: robot time of the report it was made from.
        pose: the estimated pose on the map.
        covariance: of ``pose`` (m², rad²).
        status: see :data:`LocalizationStatus`.
        score: 0–1, how well the latest sonar ranges agree with the map at ``pose``
            (``nan`` where the localizer does not measure it).
        map_from_odom: the frame correction: ``pose = map_from_odom ⊕ odometric pose``.
    """

    t_s: float
    pose: Pose
    covariance: Covariance
    status: LocalizationStatus
    score: float
    map_from_odom: Pose

    @property
    def std_xy_m(self) -> float:
        """The larger standard deviation of the position (m)."""
        c = np.array(self.covariance, dtype=np.float64)[:2, :2]
        return float(math.sqrt(max(0.0, float(np.linalg.eigvalsh(c)[-1]))))

    @property
    def std_theta_rad(self) -> float:
        """The standard deviation of the heading (rad)."""
        return math.sqrt(max(0.0, self.covariance[2][2]))


class Localizer(Protocol):
    """One pose source for the navigator: odometric reports in, map-frame reports out."""

    @property
    def estimate(self) -> PoseEstimate:
        """The belief after the latest :meth:`locate` or :meth:`set_pose`."""
        ...

    def locate(self, obs: Observation) -> Observation:
        """Take the robot's report (odometric pose) and return it with the pose on the map."""
        ...

    def refine(self) -> None:
        """Do the work of the latest report that may wait until its command is out (the MCL's
        kidnap and near-scout tests); a pose it changes is reported from the next report on.
        :meth:`locate` does it first if nobody did."""
        ...

    def set_pose(self, pose: Pose, spread: PoseSpread | None = None) -> None:
        """Tell the localizer where the robot is on the map now (an operator's "set pose")."""
        ...

    def particles(self, max_count: int = 200) -> NDArray[np.float64]:
        """Up to ``max_count`` hypotheses as an (N, 3) array of map poses, for display."""
        ...


class OdometryLocalizer:
    """Dead reckoning: the map pose is a fixed frame composed with the odometry.

    What carga did before it localized on the map; kept as the ``odometry`` baseline of the
    benchmarks. Its covariance grows with the distance driven (``drift_per_m``), but it
    cannot notice that it is wrong, so it always reports ``localized``.

    Args:
        initial_pose: the map pose of the robot when its odometry reads ``odom_pose``.
        odom_pose: the odometric pose at that moment (a P3-DX starts at zero).
        drift_per_m: position standard deviation gained per metre driven (m/m).
        anchor_on_first_report: take ``odom_pose`` from the first report instead (for a
            caller that knows the map pose but not what the odometry will read).
    """

    def __init__(
        self,
        initial_pose: Pose = Pose(),
        odom_pose: Pose = Pose(),
        drift_per_m: float = 0.02,
        *,
        anchor_on_first_report: bool = False,
    ) -> None:
        self.drift_per_m = drift_per_m
        self._odom = odom_pose
        self._initial_pose = initial_pose
        self._unanchored = anchor_on_first_report
        self._map_from_odom = initial_pose.compose(odom_pose.inverse())
        self._variance_m2 = 0.0
        self._estimate = self._make(0.0)

    def _make(self, t_s: float) -> PoseEstimate:
        sd_xy = math.sqrt(self._variance_m2)
        sd_th = min(math.pi, sd_xy)  # about a radian of heading per metre of position
        pose = self._map_from_odom.compose(self._odom)
        return PoseEstimate(
            t_s,
            pose,
            diagonal_covariance(sd_xy, sd_th),
            "localized",
            math.nan,
            self._map_from_odom,
        )

    @property
    def estimate(self) -> PoseEstimate:
        """The belief after the latest report."""
        return self._estimate

    def locate(self, obs: Observation) -> Observation:
        """The report with its pose moved to the map by the fixed frame."""
        if self._unanchored:
            self._unanchored = False
            self._odom = obs.pose
            self._map_from_odom = self._initial_pose.compose(obs.pose.inverse())
        step = math.hypot(obs.pose.x - self._odom.x, obs.pose.y - self._odom.y)
        self._variance_m2 += (self.drift_per_m * step) ** 2 + 1e-4 * self.drift_per_m * step
        self._odom = obs.pose
        self._estimate = self._make(obs.t_s)
        return replace(obs, pose=self._estimate.pose)

    def refine(self) -> None:
        """Nothing waits: the frame is fixed."""

    def set_pose(self, pose: Pose, spread: PoseSpread | None = None) -> None:
        """Re-anchor the frame so the current odometric pose maps to ``pose``."""
        self._unanchored = False
        self._map_from_odom = pose.compose(self._odom.inverse())
        s = spread or PoseSpread(0.0, 0.0)
        self._variance_m2 = s.xy_m * s.xy_m
        self._estimate = self._make(self._estimate.t_s)

    def particles(self, max_count: int = 200) -> NDArray[np.float64]:
        """One hypothesis: the estimate itself."""
        p = self._estimate.pose
        return np.array([[p.x, p.y, p.theta]], dtype=np.float64)[:max_count]
