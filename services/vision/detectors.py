"""Detectors as plug-ins of the vision service: anything that takes one RGB-D frame and returns
the contract's ``Detection`` values in the camera optical frame.

A detector is a callable ``(rgb (H, W, 3) uint8, depth (H, W) float32 [m] with 0 = no reading,
intrinsics) -> list[Detection]``; it should set ``covariance`` (6, 6, row-major, optical frame)
where it can (the object memory assumes :data:`DEFAULT_SIGMA` otherwise). The textured can and
the forearm registration (issue 11, items 3-4, built separately) drop in as such callables:
add them to :data:`DETECTORS` under a name and pass ``--detectors marker,can``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np

from schemas.vision import Detection
from services.sim.camera import Intrinsics


class Detector(Protocol):
    def __call__(self, rgb: np.ndarray, depth: np.ndarray, intrinsics: Intrinsics) -> list[Detection]: ...


DEFAULT_SIGMA = (0.02, 0.1)
"""σ of position [m] and rotation [rad] assumed for a detection without a covariance."""


def marker_detector() -> Detector:
    """ArUco markers and the user's head from the HMD marker (:mod:`services.vision.markers`)."""
    from services.vision.marker_detections import marker_detections
    from services.vision.markers import MarkerDetector

    detector = MarkerDetector()

    def detect(rgb: np.ndarray, depth: np.ndarray, intrinsics: Intrinsics) -> list[Detection]:
        return marker_detections(detector.detect(rgb, depth, intrinsics))

    return detect


DETECTORS: dict[str, Callable[[], Detector]] = {"marker": marker_detector}
"""Detector factories by the name ``surrogate vision --detectors`` takes."""


def build_detectors(names: list[str]) -> list[tuple[str, Detector]]:
    """The named detectors, built; an unknown name is an error that lists the known ones."""
    unknown = [n for n in names if n not in DETECTORS]
    if unknown:
        raise ValueError(f"unknown detector(s) {unknown}; known: {sorted(DETECTORS)}")
    return [(name, DETECTORS[name]()) for name in names]


def detection_covariance(detection: Detection) -> np.ndarray:
    """The detection's covariance (6, 6), or the default one (:data:`DEFAULT_SIGMA`)."""
    if detection.covariance is not None:
        return np.array(detection.covariance, float).reshape(6, 6)
    position, rotation = DEFAULT_SIGMA
    return np.diag([position**2] * 3 + [rotation**2] * 3)
