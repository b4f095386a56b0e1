"""The localizer's belief in the scene: its particle cloud and its 95 % uncertainty ellipse,
coloured by status (green localized, amber uncertain, red lost)."""

from __future__ import annotations

import numpy as np
import viser
from numpy.typing import NDArray

from core.localization.base import LocalizationStatus, PoseEstimate
from web.draw import RGB, covariance_ellipse, particle_points

#: Height of the cloud and the ellipse above the map (below the robot's body).
Z_BELIEF_M = 0.04
#: 2.45 σ of a 2-D Gaussian holds 95 % of its mass.
ELLIPSE_SIGMAS = 2.45
STATUS_RGB: dict[LocalizationStatus, RGB] = {
    "localized": (47, 158, 68),
    "uncertain": (250, 176, 5),
    "lost": (224, 49, 49),
}


class BeliefLayer:
    """The scene nodes that show one localizer's estimate."""

    def __init__(self, scene: viser.SceneApi) -> None:
        self._cloud = scene.add_point_cloud(
            "/localization/particles",
            np.zeros((1, 3), np.float32),
            (134, 142, 150),
            point_size=0.04,
            point_shape="circle",
            precision="float32",
            visible=False,
        )
        self._ellipse = scene.add_line_segments(
            "/localization/ellipse",
            np.zeros((1, 2, 3), np.float32),
            STATUS_RGB["localized"],
            thickness=0.02,
            visible=False,
        )
        self._status: LocalizationStatus | None = None  # the ellipse's colour

    def show(self, estimate: PoseEstimate | None, particles: NDArray[np.float64] | None) -> None:
        """Draw ``estimate`` (None hides it) and, when given, a fresh particle cloud."""
        if estimate is None:
            self._ellipse.visible = False
            self._cloud.visible = False
            return
        cov = np.asarray(estimate.covariance, dtype=np.float64)
        ring = covariance_ellipse(estimate.pose.x, estimate.pose.y, cov, ELLIPSE_SIGMAS, Z_BELIEF_M)
        self._ellipse.points = ring
        if estimate.status != self._status:
            self._status = estimate.status
            rgb = np.array(STATUS_RGB[estimate.status], dtype=np.uint8)
            self._ellipse.colors = np.ascontiguousarray(np.broadcast_to(rgb, ring.shape))
        self._ellipse.visible = True
        if particles is not None and len(particles) > 1:
            self._cloud.points = particle_points(particles, Z_BELIEF_M)
            self._cloud.visible = True
        elif particles is not None:
            self._cloud.visible = False
