"""Depth image to point cloud, and boxes that crop it (numpy only).

Points are in the camera optical frame (OpenCV: z forward, x right, y down) [m]. A depth pixel
that is 0 or NaN is *no reading* and gives no point.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.sim.camera import Intrinsics


def back_project(depth: np.ndarray, intrinsics: Intrinsics, stride: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """The points of a depth image and the pixels they came from.

    ``depth`` : (H, W) float [m], z along the optical axis, 0 or NaN = no reading.
    ``stride`` : keep every ``stride``-th row and column (1 = every pixel).
    Returns ``points`` (N, 3) [m] in the optical frame and ``pixels`` (N, 2) int ``(u, v)`` [px].
    """
    if stride < 1:
        raise ValueError(f"stride must be a positive integer, got {stride}")
    rows = np.arange(0, depth.shape[0], stride)
    cols = np.arange(0, depth.shape[1], stride)
    z = depth[np.ix_(rows, cols)].astype(np.float64)
    v, u = np.meshgrid(rows, cols, indexing="ij")
    valid = np.isfinite(z) & (z > 0)
    z, u, v = z[valid], u[valid], v[valid]
    x = (u - intrinsics.cx) / intrinsics.fx * z
    y = (v - intrinsics.cy) / intrinsics.fy * z
    return np.column_stack([x, y, z]), np.column_stack([u, v]).astype(int)


def transform_points(transform: np.ndarray, points: np.ndarray) -> np.ndarray:
    """``points`` (N, 3) mapped by the homogeneous ``transform`` (4, 4): ``R·p + t``, (N, 3)."""
    return points @ transform[:3, :3].T + transform[:3, 3]


def invert_transform(transform: np.ndarray) -> np.ndarray:
    """The inverse of a rigid homogeneous transform (4, 4)."""
    out = np.eye(4)
    out[:3, :3] = transform[:3, :3].T
    out[:3, 3] = -transform[:3, :3].T @ transform[:3, 3]
    return out


def make_transform(rotation: np.ndarray, position: np.ndarray) -> np.ndarray:
    """Homogeneous (4, 4) from a rotation (3, 3) and a translation (3,)."""
    out = np.eye(4)
    out[:3, :3] = rotation
    out[:3, 3] = position
    return out


@dataclass(frozen=True)
class OrientedBox:
    """A box given in its own frame: ``T_camera_box`` (4, 4) maps box-frame points to the
    optical frame; the box spans ``lower_m`` (3,) to ``upper_m`` (3,) [m] along its axes."""

    T_camera_box: np.ndarray
    lower_m: np.ndarray
    upper_m: np.ndarray

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Which of ``points`` (N, 3) [m, optical frame] lie inside, (N,) bool."""
        local = transform_points(invert_transform(self.T_camera_box), points)
        return np.all((local >= self.lower_m) & (local <= self.upper_m), axis=1)
