"""The user's forearm as a detector plug-in: :class:`~.forearm.tracker.ForearmTracker` per frame,
its result as the wire's ``Detection`` (``user_forearm``, kind ``body_part``).

The registration runs on the box around the user placed from the HMD marker's pose
(:func:`~.forearm.crop.user_forearm_crop`), which the service passes in the
:class:`~.detectors.FrameContext` (seen in this frame, or remembered in the map); without it and
without a track there is nothing to search and the frame gives nothing, quietly. The template is
loaded (recorded if missing, :mod:`.model_files`) on the first frame.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from schemas.base import Pose, Quaternion, Vector3
from schemas.vision import Detection
from services.sim.camera import Intrinsics
from services.vision.detectors import FrameContext
from services.vision.forearm.crop import user_forearm_crop
from services.vision.forearm.detection import ForearmDetection
from services.vision.forearm.tracker import ForearmTracker


def forearm_detection(forearm: ForearmDetection) -> Detection:
    """The wire value of one forearm detection (optical frame)."""
    x, y, z = (float(v) for v in forearm.position_m)
    qx, qy, qz, qw = (float(v) for v in forearm.quaternion_xyzw())
    covariance = 0.5 * (forearm.covariance + forearm.covariance.T)
    return Detection(
        object_id=forearm.object_id,
        kind="body_part",
        detector="body_part",
        pose=Pose(position=Vector3(x=x, y=y, z=z), orientation=Quaternion(x=qx, y=qy, z=qz, w=qw)),
        confidence=float(np.clip(forearm.confidence, 0.0, 1.0)),
        bbox=[float(v) for v in forearm.bbox_px],
        covariance=[float(v) for v in covariance.reshape(-1)],
    )


class ForearmPlugin:
    """``(rgb, depth, intrinsics, context) -> [Detection]``: registered on the crop around the user
    when not tracked, tracked with ICP while it is. ``template_path``: the template (default
    :data:`services.vision.model_files.DEFAULT_FOREARM_TEMPLATE`)."""

    def __init__(self, template_path: Path | str | None = None) -> None:
        self.template_path = template_path
        self.tracker: ForearmTracker | None = None

    def _ready(self) -> ForearmTracker:
        if self.tracker is None:
            from services.vision.forearm.registration import ForearmRegistration
            from services.vision.model_files import forearm_template

            self.tracker = ForearmTracker(ForearmRegistration().fit(forearm_template(self.template_path)))
        return self.tracker

    def __call__(
        self, rgb: np.ndarray, depth: np.ndarray, intrinsics: Intrinsics, context: FrameContext
    ) -> list[Detection]:
        tracker = self._ready()
        marker = context.hmd_marker_in_camera
        if tracker.previous is None and marker is None:
            return []  # no track and nowhere to look: the user has not been seen
        crop = None if marker is None else user_forearm_crop(marker)
        return [forearm_detection(found) for found in tracker.update(depth, intrinsics, crop)]
