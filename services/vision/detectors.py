"""Detectors as plug-ins of the vision service: anything that takes one RGB-D frame and returns
the contract's ``Detection`` values in the camera optical frame.

A detector is a callable ``(rgb (H, W, 3) uint8, depth (H, W) float32 [m] with 0 = no reading,
intrinsics, context) -> list[Detection]``; it should set ``covariance`` (6, 6, row-major,
optical frame) where it can (the object memory assumes :data:`DEFAULT_SIGMA` otherwise) and
``bbox`` (the ui puts a stimulus over it). ``context`` (:class:`FrameContext`) carries what the
service knows about the frame beyond its pixels: the HMD marker's pose, from this frame or from
the object memory (the forearm is searched in a box placed from it).

:data:`DETECTORS` names them for ``surrogate vision --detectors``; each entry says whether the
detector is *heavy* (tens to hundreds of milliseconds a frame): heavy detectors run on the
service's worker thread at the rate they can keep (:mod:`.detector_worker`), the others on
every frame.

- ``marker``: ArUco markers and ``user_head`` from the HMD marker (light);
- ``can``: the textured can without a marker (:mod:`.textured`, tracked frame to frame; heavy);
- ``forearm``: the user's forearm registered on the point cloud (:mod:`.forearm`, tracked with
  ICP; heavy).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from schemas.vision import Detection
from services.sim.camera import Intrinsics


@dataclass(frozen=True)
class FrameContext:
    """What a detector may use besides the frame: ``hmd_marker_in_camera`` (4, 4), the HMD
    marker's pose ``T_camera_marker`` in this frame's optical frame (ArUco's marker frame), seen
    in this frame or carried from the object memory through the camera's map pose; ``None``
    when vision has not seen it yet."""

    hmd_marker_in_camera: np.ndarray | None = None


class Detector(Protocol):
    def __call__(
        self, rgb: np.ndarray, depth: np.ndarray, intrinsics: Intrinsics, context: FrameContext
    ) -> list[Detection]: ...


@dataclass(frozen=True)
class DetectorSpec:
    """A detector factory and whether the detector is ``heavy`` (run on the worker thread)."""

    factory: Callable[[], Detector]
    heavy: bool


DEFAULT_SIGMA = (0.02, 0.1)
"""σ of position [m] and rotation [rad] assumed for a detection without a covariance."""


def marker_detector() -> Detector:
    """ArUco markers and the user's head from the HMD marker (:mod:`services.vision.markers`)."""
    from services.vision.marker_detections import marker_detections
    from services.vision.markers import MarkerDetector

    detector = MarkerDetector()

    def detect(rgb: np.ndarray, depth: np.ndarray, intrinsics: Intrinsics, context: FrameContext) -> list[Detection]:
        return marker_detections(detector.detect(rgb, depth, intrinsics))

    return detect


def can_detector() -> Detector:
    """The textured can (:mod:`services.vision.can_detections`); builds its model file if missing."""
    from services.vision.can_detections import CanPlugin

    return CanPlugin()


def forearm_detector() -> Detector:
    """The user's forearm (:mod:`services.vision.forearm_detections`); records its template if missing."""
    from services.vision.forearm_detections import ForearmPlugin

    return ForearmPlugin()


DETECTORS: dict[str, DetectorSpec] = {
    "marker": DetectorSpec(marker_detector, heavy=False),
    "can": DetectorSpec(can_detector, heavy=True),
    "forearm": DetectorSpec(forearm_detector, heavy=True),
}
"""Detector factories by the name ``surrogate vision --detectors`` takes."""


def check_detector_names(names: list[str]) -> None:
    """An unknown name is an error that lists the known ones."""
    unknown = [n for n in names if n not in DETECTORS]
    if unknown:
        raise ValueError(f"unknown detector(s) {unknown}; known: {sorted(DETECTORS)}")


def build_detectors(names: list[str]) -> list[tuple[str, Detector]]:
    """The named detectors, built (see :func:`check_detector_names`)."""
    check_detector_names(names)
    return [(name, DETECTORS[name].factory()) for name in names]


def detection_covariance(detection: Detection) -> np.ndarray:
    """The detection's covariance (6, 6), or the default one (:data:`DEFAULT_SIGMA`)."""
    if detection.covariance is not None:
        return np.array(detection.covariance, float).reshape(6, 6)
    position, rotation = DEFAULT_SIGMA
    return np.diag([position**2] * 3 + [rotation**2] * 3)
