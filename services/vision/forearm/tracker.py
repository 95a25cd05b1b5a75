"""The forearm pipeline per frame: register on the crop around the user, then track with ICP.

``ForearmTracker(registration).update(depth, intrinsics, crop)`` returns ``[]`` or one
:class:`~.detection.ForearmDetection`. With a previous pose it first tracks: ICP from that pose
on the points near it (:func:`~.crop.tracking_crop`); if tracking is rejected (the arm left the
view, moved too far between frames, or is hidden) it registers afresh on ``crop`` in the same
frame. Bad input (depth of the wrong shape or type, inf or negative values, no usable
calibration, nothing in the crop) gives ``[]`` and a logged warning naming the reason, never an
exception; ``last_reason`` keeps it for the caller. Depth pixels that are 0 or NaN are no
reading (they give no points), as in :mod:`services.vision.frame_check`.
"""

from __future__ import annotations

import logging

import numpy as np

from services.sim.camera import Intrinsics
from services.vision.forearm.crop import tracking_crop
from services.vision.forearm.detection import ForearmDetection
from services.vision.forearm.point_cloud import OrientedBox, back_project
from services.vision.forearm.pose_quality import image_box
from services.vision.forearm.registration import ForearmRegistration, Registration
from services.vision.frame_check import calibration_problem, depth_problem

log = logging.getLogger(__name__)


class ForearmTracker:
    """Stateful: keeps the last accepted pose (``None`` until a registration succeeds).

    ``registration``: a fitted :class:`~.registration.ForearmRegistration`; ``stride``: use every
    ``stride``-th depth row and column (1 = all 640x480 pixels; the 5 mm voxel grid thins them
    anyway); ``tracking_margin_m`` [m]: how far beyond the template's extent tracking looks.
    """

    def __init__(self, registration: ForearmRegistration, stride: int = 1, tracking_margin_m: float = 0.08) -> None:
        if not hasattr(registration, "template_cloud_"):
            raise ValueError("ForearmTracker needs a fitted ForearmRegistration: call .fit(template) first")
        self.registration = registration
        self.stride = stride
        self.tracking_margin_m = tracking_margin_m
        self.previous: np.ndarray | None = None
        self.last_reason: str | None = None

    def reset(self) -> None:
        """Forget the last pose: the next frame registers afresh."""
        self.previous = None

    def update(
        self, depth: np.ndarray, intrinsics: Intrinsics | None, crop: OrientedBox | None
    ) -> list[ForearmDetection]:
        """One frame: ``depth`` (H, W) float [m] (0 or NaN = no reading), its ``intrinsics``, and the
        ``crop`` to register on (``None``: track only; without a previous pose nothing is found)."""
        problem = calibration_problem(intrinsics) or (
            depth_problem(depth, intrinsics) if intrinsics is not None else None
        )
        if problem is None and depth is None:
            problem = "no depth image: the forearm is found in the point cloud"
        if problem is not None:
            return self._nothing(f"forearm frame skipped: {problem}")
        assert intrinsics is not None
        points, _ = back_project(depth, intrinsics, self.stride)
        if len(points) == 0:
            return self._nothing("forearm frame skipped: the depth image has no reading at all")
        if self.previous is not None:
            near = tracking_crop(self.previous, self.registration.template_points_, self.tracking_margin_m)
            tracked = self.registration.refine(points[near.contains(points)], self.previous, depth, intrinsics)
            if tracked.accepted:
                return self._found(tracked, intrinsics, tracked=True)
            log.info("forearm track lost (%s); registering afresh", tracked.reason)
            self.previous = None
        if crop is None:
            return self._nothing("forearm not tracked and no crop around the user to register on")
        inside = points[crop.contains(points)]
        if len(inside) == 0:
            return self._nothing("forearm not found: the crop holds no depth reading")
        registered = self.registration.register(inside, depth, intrinsics)
        if not registered.accepted:
            return self._nothing(f"forearm not found: {registered.reason}")
        return self._found(registered, intrinsics, tracked=False)

    def _nothing(self, reason: str) -> list[ForearmDetection]:
        self.last_reason = reason
        log.warning(reason)
        return []

    def _found(self, result: Registration, intrinsics: Intrinsics, tracked: bool) -> list[ForearmDetection]:
        self.previous = result.T_camera_forearm
        self.last_reason = None
        transform = result.T_camera_forearm
        detection = ForearmDetection(
            rotation=transform[:3, :3].copy(),
            position_m=transform[:3, 3].copy(),
            covariance=result.covariance,
            confidence=self.registration.confidence(result),
            bbox_px=image_box(result.visibility.pixels),
            fitness=result.visibility.fitness,
            inlier_rmse_m=result.inlier_rmse_m,
            tracked=tracked,
        )
        return [detection]
