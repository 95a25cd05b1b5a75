"""What the forearm pipeline reports for one detection: a small, immutable value."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

FOREARM_OBJECT_ID = "user_forearm"


@dataclass(frozen=True)
class ForearmDetection:
    """The user's forearm in the camera optical frame (OpenCV: z forward, x right, y down).

    ``rotation`` (3, 3): the forearm frame's axes as columns (the ``user_forearm`` site's frame:
    x along the forearm towards the hand, y to the user's left, z up at rest). ``position_m``
    (3,) [m]: the forearm frame's origin (mid forearm, on its top surface). ``covariance``
    (6, 6): of ``[x, y, z, rx, ry, rz]``, position [m²] and a small rotation vector applied on
    the left [rad²], both in the optical frame (first-order, from the ICP's information matrix
    scaled by its inlier RMSE²; see ``docs/vision_forearm.md``). ``confidence`` in [0, 1]: the
    visible-template fitness times ``exp(−rmse²/(2·scale²))``, a heuristic, not a calibrated
    probability. ``bbox_px``: ``(x, y, width, height)`` [px] of the visible template's
    projection. ``fitness``: the fraction of the template points that should be visible and agree
    with the depth image; ``inlier_rmse_m`` [m]: ICP's RMSE over its correspondences;
    ``tracked``: the pose came from ICP started at the previous pose (``False``: a fresh
    registration with features and RANSAC).
    """

    rotation: np.ndarray
    position_m: np.ndarray
    covariance: np.ndarray
    confidence: float
    bbox_px: tuple[float, float, float, float]
    fitness: float
    inlier_rmse_m: float
    tracked: bool
    object_id: str = FOREARM_OBJECT_ID

    def quaternion_xyzw(self) -> np.ndarray:
        """The rotation as a unit quaternion ``[x, y, z, w]`` (the wire's order), (4,)."""
        return Rotation.from_matrix(self.rotation).as_quat()

    def transform(self) -> np.ndarray:
        """Homogeneous ``T_camera_forearm`` (4, 4): maps forearm-frame points [m] to the optical frame."""
        out = np.eye(4)
        out[:3, :3] = self.rotation
        out[:3, 3] = self.position_m
        return out
