"""The textured can as a detector plug-in: :class:`~.textured.tracker.CanTracker` per frame, its
result as the wire's ``Detection`` (``can``, kind ``object``, detector ``textured``).

The model file is loaded (built if missing, :mod:`.model_files`) on the first frame, so the
service starts at once and the worker thread pays the cost. The covariance is the detector's:
position [m²] and the rotation vector [rad²] in the optical frame, cross terms zero
(:class:`~.textured.detection.CanDetection`); the box is the can's outline in the image.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from schemas.base import Pose, Quaternion, Vector3
from schemas.vision import Detection
from services.sim.camera import Intrinsics
from services.vision.detectors import FrameContext
from services.vision.textured.detection import CanDetection
from services.vision.textured.tracker import CanTracker

log = logging.getLogger("surrogate.vision.can")


def can_detection(can: CanDetection) -> Detection:
    """The wire value of one can detection (optical frame)."""
    x, y, z = (float(v) for v in can.position_m)
    qx, qy, qz, qw = (float(v) for v in can.quaternion_xyzw)
    covariance = 0.5 * (can.covariance + can.covariance.T)
    return Detection(
        object_id=can.object_id,
        kind="object",
        detector="textured",
        pose=Pose(position=Vector3(x=x, y=y, z=z), orientation=Quaternion(x=qx, y=qy, z=qz, w=qw)),
        confidence=float(np.clip(can.confidence, 0.0, 1.0)),
        bbox=[float(v) for v in can.box_xywh],
        covariance=[float(v) for v in covariance.reshape(-1)],
    )


class CanPlugin:
    """``(rgb, depth, intrinsics, context) -> [Detection]``: the can tracked frame to frame
    (searched in a window around its last outline, the whole frame when lost). ``model_path``:
    the can model (default :data:`services.vision.model_files.DEFAULT_CAN_MODEL`)."""

    def __init__(self, model_path: Path | str | None = None) -> None:
        self.model_path = model_path
        self.tracker: CanTracker | None = None

    def _ready(self) -> CanTracker:
        if self.tracker is None:
            from services.vision.model_files import can_model
            from services.vision.textured.detector import CanDetector

            self.tracker = CanTracker(CanDetector().fit(can_model(self.model_path)))
        return self.tracker

    def __call__(
        self, rgb: np.ndarray, depth: np.ndarray, intrinsics: Intrinsics, context: FrameContext
    ) -> list[Detection]:
        result = self._ready().update(rgb, depth, intrinsics)
        return [can_detection(can) for can in result.detections]
