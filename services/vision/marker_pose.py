"""What the marker pipeline reports for one marker: a small, immutable value."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.vision.slam.se3 import rotation_to_quaternion_xyzw


@dataclass(frozen=True)
class MarkerPose:
    """One detected ArUco marker, in the camera optical frame (OpenCV: z forward, x right, y down).

    ``rotation`` (3, 3): the marker's axes as columns (ArUco's marker frame: x to the marker's
    right, y to its top, z out of its face). ``position_m`` (3,) [m]: the marker's centre.
    ``covariance`` (6, 6): of ``[x, y, z, rx, ry, rz]``, position [m²] and a small rotation
    vector applied on the left, both in the optical frame [rad²]. ``confidence`` in [0, 1]
    (a heuristic score, not a calibrated probability: see ``docs/vision.md``). ``bbox_px``:
    ``(x, y, width, height)`` [px] of the corners' bounding box. ``corners_px`` (4, 2) [px]:
    the refined corners in ArUco's order (top-left, top-right, bottom-right, bottom-left of the
    marker). ``depth_refined``: the position and normal come from the depth image;
    ``ambiguous``: the two IPPE solutions could not be told apart.
    """

    marker_id: int
    rotation: np.ndarray
    position_m: np.ndarray
    covariance: np.ndarray
    confidence: float
    bbox_px: tuple[float, float, float, float]
    corners_px: np.ndarray
    depth_refined: bool
    ambiguous: bool

    def quaternion_xyzw(self) -> np.ndarray:
        """The rotation as a unit quaternion ``[x, y, z, w]`` (the wire's order), (4,)."""
        return rotation_to_quaternion_xyzw(self.rotation)

    def transform(self) -> np.ndarray:
        """Homogeneous ``T_camera_marker`` (4, 4): maps marker-frame points [m] to the optical frame."""
        out = np.eye(4)
        out[:3, :3] = self.rotation
        out[:3, 3] = self.position_m
        return out
