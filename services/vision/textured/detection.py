"""What the can detector reports: one small record per detection, and per frame the detections
or the reason there are none."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation


@dataclass(frozen=True)
class CanDetection:
    """A can found in one frame, in the camera's optical frame (OpenCV: z forward, x right, y down).

    ``position_m`` (3,) [m]: the can's centre; ``rotation`` (3, 3): the can frame's axes (z along
    the can's axis, x at the label's column 0) in the optical frame; ``covariance`` (6, 6): of
    ``[x, y, z]`` [m²] and of the rotation vector ``[rx, ry, rz]`` [rad²] (PnP's Rodrigues vector
    of ``rotation``; nominal for a detection made by the tabletop search), in that order; the
    position and rotation blocks are estimated separately and the cross terms are zero; ``confidence`` in [0, 1]; ``box_xywh`` the can's outline in the image [px];
    ``n_inliers`` the RANSAC inliers; ``depth_prior`` which depth prior refined the position
    (``"table+cylinder"`` or ``"cylinder"``)."""

    object_id: str
    position_m: np.ndarray
    rotation: np.ndarray
    covariance: np.ndarray
    confidence: float
    box_xywh: tuple[int, int, int, int]
    n_inliers: int
    label_score: float
    depth_prior: str

    @property
    def quaternion_xyzw(self) -> np.ndarray:
        """The rotation as a quaternion ``[x, y, z, w]`` (scalar last, as on the wire)."""
        return Rotation.from_matrix(self.rotation).as_quat()


@dataclass(frozen=True)
class FrameResult:
    """The detections of one frame; ``reason`` says why there are none (``None`` when there are);
    ``refused`` is true when the frame itself could not be used (size, encoding, depth)."""

    detections: tuple[CanDetection, ...]
    reason: str | None = None
    refused: bool = False

    @classmethod
    def empty(cls, reason: str, refused: bool = False) -> FrameResult:
        return cls((), reason, refused)
