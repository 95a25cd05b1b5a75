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

from services.camera.surface import pixel_grid, pixel_rays


def image_motion_px_per_s(
    depth_m: np.ndarray, camera_matrix: np.ndarray, linear_mps: np.ndarray, angular_radps: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Image velocity ``(u̇, v̇)`` each (H, W) float32 [px/s] of the static scene seen in
    ``depth_m`` (H, W) [m] for camera velocities ``linear_mps`` (3,) [m/s] and ``angular_radps``
    (3,) [rad/s] in the optical frame; pixels without depth move with the rotation only (a point
    at infinity)."""
    height, width = depth_m.shape
    x_grid, y_grid = pixel_rays(camera_matrix, height, width)
    x, y = x_grid[:1, :], y_grid[:, :1]  # (1, W) and (H, 1): the interaction matrix is separable
    vx, vy, vz = (float(c) for c in linear_mps)
    wx, wy, wz = (float(c) for c in angular_radps)
    # the rotation's part: x·y·ω_x − (1 + x²)·ω_y + y·ω_z and (1 + y²)·ω_x − x·y·ω_y − x·ω_z
    x_dot = np.multiply(x * np.float32(wx), y)
    x_dot += -(1 + x * x) * np.float32(wy)
    x_dot += y * np.float32(wz)
    y_dot = np.multiply(x * np.float32(-wy), y)
    y_dot += (1 + y * y) * np.float32(wx)
    y_dot -= x * np.float32(wz)
    if vx or vy or vz:  # the translation's part: (−v_x + x·v_z)/Z and (−v_y + y·v_z)/Z
        valid = depth_m > 0
        inverse_depth = np.divide(np.float32(1.0), depth_m, out=np.zeros(depth_m.shape, np.float32), where=valid)
        x_dot += inverse_depth * (x * np.float32(vz) - np.float32(vx))
        y_dot += inverse_depth * (y * np.float32(vz) - np.float32(vy))
    x_dot *= np.float32(camera_matrix[0, 0])
    y_dot *= np.float32(camera_matrix[1, 1])
    return x_dot, y_dot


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
    [0, 255]. One sample per pixel of the longest streak, at most ``max_samples``. No motion, no
    exposure or a longest streak under a quarter pixel returns ``rgb`` itself (uint8, not a copy:
    there is nothing to blur)."""
    if exposure_s <= 0 or not (np.any(linear_mps) or np.any(angular_radps)):
        return rgb
    u_dot, v_dot = image_motion_px_per_s(depth_m, camera_matrix, linear_mps, angular_radps)
    streak_px = cv2.minMaxLoc(cv2.magnitude(u_dot, v_dot))[1] * exposure_s  # the longest streak [px]
    if streak_px < 0.25:
        return rgb
    n_samples = min(max_samples, max(2, math.ceil(streak_px) + 1))
    height, width = depth_m.shape
    columns, rows = pixel_grid(height, width)
    # warped as four channels: OpenCV's bilinear remap of float32 RGBA is vectorised and twice as
    # fast as RGB, with the same values per channel
    image = cv2.cvtColor(rgb, cv2.COLOR_RGB2RGBA).astype(np.float32)
    accumulated = np.empty_like(image)  # the first sample is written here, the others added
    sample = np.empty_like(image)
    map_u, map_v = np.empty_like(u_dot), np.empty_like(v_dot)
    for index, fraction in enumerate(np.linspace(-0.5, 0.5, n_samples)):
        dt = np.float32(fraction * exposure_s)
        destination = accumulated if index == 0 else sample
        if dt == 0:  # the sample at mid-exposure is the image itself (the identity warp is exact)
            warped: np.ndarray = image
        else:
            np.subtract(columns, np.multiply(u_dot, dt, out=map_u), out=map_u)
            np.subtract(rows, np.multiply(v_dot, dt, out=map_v), out=map_v)
            warped = cv2.remap(
                image, map_u, map_v, dst=destination, interpolation=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
            )
        if index > 0:
            accumulated += warped
        elif warped is not accumulated:  # the first sample was the identity: copy it in
            np.copyto(accumulated, warped)
    blurred: np.ndarray = cv2.cvtColor(accumulated, cv2.COLOR_RGBA2RGB)
    return np.divide(blurred, np.float32(n_samples), out=blurred)
