"""A marker drawn into a pinhole image at a known pose, with its exact depth (no MuJoCo): the
seeded ground truth of the pure marker tests."""

from __future__ import annotations

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from services.sim.camera import Intrinsics
from sim.people import MARKER_PLATE_M
from sim.textures import aruco_marker_image

INTRINSICS = Intrinsics(640, 480, 579.4, 579.4, 319.5, 239.5)
BACKGROUND_DEPTH_M = 2.5
SUPERSAMPLE = 4


def marker_pose(distance_m: float, tilt_deg: tuple[float, float, float], offset_px: tuple[float, float] = (0, 0)):
    """Rotation (3, 3) and position (3,) [m] of a marker facing the camera, turned by ``tilt_deg``
    (x, y, z Euler [deg], marker frame) from facing it head-on, its centre at ``offset_px`` from
    the principal point."""
    facing = np.diag([1.0, -1.0, -1.0])  # marker x right, y up, z towards the camera
    rotation = facing @ Rotation.from_euler("xyz", tilt_deg, degrees=True).as_matrix()
    ray = np.array([offset_px[0] / INTRINSICS.fx, offset_px[1] / INTRINSICS.fy, 1.0])
    return rotation, distance_m * ray / np.linalg.norm(ray)


def render_marker(rotation: np.ndarray, position: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """RGB (480, 640, 3) uint8 of the HMD marker plate (10 cm, 8 cm marker) at the pose, on grey,
    and its exact z-depth (480, 640) float32 [m] (the background at 2.5 m)."""
    texture = aruco_marker_image()
    side_px = texture.shape[0]
    metres_per_px = MARKER_PLATE_M / side_px
    # texture pixel (i, j) → marker-frame point: x right, y up, origin at the plate centre
    to_marker = np.array([[metres_per_px, 0, -MARKER_PLATE_M / 2], [0, -metres_per_px, MARKER_PLATE_M / 2], [0, 0, 1]])
    k = INTRINSICS.matrix()
    scale = np.diag([SUPERSAMPLE, SUPERSAMPLE, 1.0])
    shift = np.array([[1, 0, (SUPERSAMPLE - 1) / 2], [0, 1, (SUPERSAMPLE - 1) / 2], [0, 0, 1]])
    plane_to_image = k @ np.column_stack([rotation[:, 0], rotation[:, 1], position])
    homography = shift @ scale @ plane_to_image @ to_marker
    big = (INTRINSICS.width * SUPERSAMPLE, INTRINSICS.height * SUPERSAMPLE)
    grey = np.full((big[1], big[0], 3), 110, np.uint8)
    warped = cv2.warpPerspective(texture, homography, big, dst=grey, borderMode=cv2.BORDER_TRANSPARENT)
    rgb = cv2.resize(warped, (INTRINSICS.width, INTRINSICS.height), interpolation=cv2.INTER_AREA)
    mask = cv2.warpPerspective(
        np.ones(texture.shape[:2], np.uint8), plane_to_image @ to_marker, (INTRINSICS.width, INTRINSICS.height)
    )
    normal = rotation[:, 2]
    u, v = np.meshgrid(np.arange(INTRINSICS.width), np.arange(INTRINSICS.height))
    rays = np.stack([(u - INTRINSICS.cx) / INTRINSICS.fx, (v - INTRINSICS.cy) / INTRINSICS.fy, np.ones(u.shape)], -1)
    plane_depth = (normal @ position) / (rays @ normal)
    depth = np.where(mask > 0, plane_depth, BACKGROUND_DEPTH_M).astype(np.float32)
    return rgb, depth
