"""Synthetic depth images of the forearm template at a known pose, for tests without a renderer.

The template is recorded once per test session from the simulator (a few noise-free renders,
~2 s); a frame is the template's points, placed at ``T_camera_forearm``, splatted into a depth
image (nearest point per pixel, 3x3 footprint) in front of a wall.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
from scipy.spatial.transform import Rotation

from services.sim.camera import Intrinsics
from services.vision.forearm.point_cloud import make_transform, transform_points

INTRINSICS = Intrinsics(640, 480, 579.4, 579.4, 319.5, 239.5)


def pose(position_m: tuple[float, float, float], rotvec_deg: tuple[float, float, float]) -> np.ndarray:
    """``T_camera_forearm`` (4, 4) from a position [m] and a rotation vector [deg] (optical frame)."""
    return make_transform(Rotation.from_rotvec(np.deg2rad(rotvec_deg)).as_matrix(), np.array(position_m))


# the forearm seen from the front-right and above, as the robot's head camera sees it
DEFAULT_POSE = pose((0.05, 0.12, 1.0), (-110.0, 20.0, 10.0))


def splat_depth(
    points_forearm_m: np.ndarray,
    T_camera_forearm: np.ndarray,
    wall_m: float | None = 1.8,
    intrinsics: Intrinsics = INTRINSICS,
) -> np.ndarray:
    """Depth (H, W) float32 [m] of the points (N, 3) placed at the pose, each covering 3x3 pixels
    (the nearest wins; the silhouette grows by a pixel), a wall at ``wall_m`` behind (``None``:
    no wall, 0 = no reading)."""
    depth = np.full((intrinsics.height, intrinsics.width), np.inf)
    points = transform_points(T_camera_forearm, points_forearm_m)
    points = points[points[:, 2] > 0.1]
    u = np.round(points[:, 0] / points[:, 2] * intrinsics.fx + intrinsics.cx).astype(int)
    v = np.round(points[:, 1] / points[:, 2] * intrinsics.fy + intrinsics.cy).astype(int)
    for du in (-1, 0, 1):
        for dv in (-1, 0, 1):
            uu, vv = u + du, v + dv
            inside = (uu >= 0) & (uu < intrinsics.width) & (vv >= 0) & (vv < intrinsics.height)
            np.minimum.at(depth, (vv[inside], uu[inside]), points[inside, 2])
    background = 0.0 if wall_m is None else wall_m
    return np.where(np.isfinite(depth), depth, background).astype(np.float32)
