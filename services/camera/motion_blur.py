"""Motion blur of the colour image while the camera moves during its exposure.

A scene point at normalised image coordinates ``(x, y)`` and depth ``Z`` moves in the image, for
a camera with linear velocity ``v`` and angular velocity ``ω`` (both in the optical frame: z
forward, x right, y down), as the interaction matrix of a point says (Chaumette & Hutchinson
2006, "Visual servo control I", eq. 11; sign: the camera's motion, the point is static):

    ẋ = −v_x/Z + x·v_z/Z + x·y·ω_x − (1 + x²)·ω_y + y·ω_z
    ẏ = −v_y/Z + y·v_z/Z + (1 + y²)·ω_x − x·y·ω_y − x·ω_z

The image is the average of the scene over the exposure: samples at times spread evenly over
the exposure, each a backward warp by the motion up to that time (centred on mid-exposure, so
the blurred image is the sharp image's pose at mid-exposure).
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from services.camera.surface import pixel_rays


def image_motion_px_per_s(
    depth_m: np.ndarray, camera_matrix: np.ndarray, linear_mps: np.ndarray, angular_radps: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Image velocity ``(u̇, v̇)`` each (H, W) [px/s] of the static scene seen in ``depth_m`` (H, W)
    [m] for camera velocities ``linear_mps`` (3,) [m/s] and ``angular_radps`` (3,) [rad/s] in the
    optical frame; pixels without depth move with the rotation only (a point at infinity)."""
    height, width = depth_m.shape
    x, y = pixel_rays(camera_matrix, height, width)
    vx, vy, vz = (float(c) for c in linear_mps)
    wx, wy, wz = (float(c) for c in angular_radps)
    inverse_depth = np.where(depth_m > 0, 1.0 / np.where(depth_m > 0, depth_m, 1.0), 0.0)
    x_dot = -vx * inverse_depth + x * vz * inverse_depth + x * y * wx - (1 + x * x) * wy + y * wz
    y_dot = -vy * inverse_depth + y * vz * inverse_depth + (1 + y * y) * wx - x * y * wy - x * wz
    return (camera_matrix[0, 0] * x_dot).astype(np.float32), (camera_matrix[1, 1] * y_dot).astype(np.float32)


def motion_blur(
    rgb: np.ndarray,
    depth_m: np.ndarray,
    camera_matrix: np.ndarray,
    linear_mps: np.ndarray,
    angular_radps: np.ndarray,
    exposure_s: float,
    max_samples: int = 16,
) -> np.ndarray:
    """``rgb`` (H, W, 3) uint8 blurred along the image motion over ``exposure_s`` [s]; float32 in
    [0, 255]. One sample per pixel of the longest streak, at most ``max_samples``; no motion or
    no exposure returns the image unchanged (as float32)."""
    image = rgb.astype(np.float32)
    if exposure_s <= 0 or not (np.any(linear_mps) or np.any(angular_radps)):
        return image
    u_dot, v_dot = image_motion_px_per_s(depth_m, camera_matrix, linear_mps, angular_radps)
    streak_px = float(np.max(np.hypot(u_dot, v_dot))) * exposure_s
    if streak_px < 0.25:
        return image
    n_samples = min(max_samples, max(2, math.ceil(streak_px) + 1))
    height, width = depth_m.shape
    columns = np.broadcast_to(np.arange(width, dtype=np.float32)[None, :], (height, width))
    rows = np.broadcast_to(np.arange(height, dtype=np.float32)[:, None], (height, width))
    accumulated = np.zeros_like(image)
    for fraction in np.linspace(-0.5, 0.5, n_samples):
        dt = np.float32(fraction * exposure_s)
        accumulated += cv2.remap(
            image,
            columns - u_dot * dt,
            rows - v_dot * dt,
            interpolation=cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_REPLICATE,
        )
    return accumulated / np.float32(n_samples)
