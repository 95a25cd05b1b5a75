"""Geometry of a metric depth image: back-projection, surface normals, incidence angles.

Depth images are z-depth along the optical axis [m], float32, shape (H, W), in the OpenCV
optical frame (z forward, x right, y down); 0 or non-finite means no reading.
"""

from __future__ import annotations

import numpy as np


def pixel_rays(camera_matrix: np.ndarray, height: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    """Normalised image coordinates ``x = (u − cx)/fx`` and ``y = (v − cy)/fy``, each (H, W).

    ``camera_matrix`` : (3, 3) pinhole ``K`` [px]. A pixel's viewing ray is ``(x, y, 1)``.
    """
    fx, fy, cx, cy = camera_matrix[0, 0], camera_matrix[1, 1], camera_matrix[0, 2], camera_matrix[1, 2]
    x = (np.arange(width, dtype=np.float32) - np.float32(cx)) / np.float32(fx)
    y = (np.arange(height, dtype=np.float32) - np.float32(cy)) / np.float32(fy)
    return np.broadcast_to(x[None, :], (height, width)), np.broadcast_to(y[:, None], (height, width))


def back_project(depth: np.ndarray, camera_matrix: np.ndarray) -> np.ndarray:
    """Points (H, W, 3) [m] in the optical frame of every pixel of ``depth`` (H, W) [m]."""
    x, y = pixel_rays(camera_matrix, *depth.shape)
    return np.stack([x * depth, y * depth, depth], axis=-1)


def surface_normals(depth: np.ndarray, camera_matrix: np.ndarray) -> np.ndarray:
    """Unit normals (H, W, 3) of the surface seen in ``depth`` (H, W) [m], facing the camera.

    Central differences of the back-projected points along u and v, crossed; pixels whose
    neighbours have no reading get a zero normal; the border takes its inner neighbour's.
    """
    z = np.where(np.isfinite(depth) & (depth > 0), depth, 0.0).astype(np.float32)
    x, y = pixel_rays(camera_matrix, *z.shape)
    px, py = x * z, y * z
    height, width = z.shape
    du = np.zeros((3, height, width), np.float32)
    dv = np.zeros((3, height, width), np.float32)
    for axis, component in enumerate((px, py, z)):
        du[axis, :, 1:-1] = component[:, 2:] - component[:, :-2]
        dv[axis, 1:-1, :] = component[2:, :] - component[:-2, :]
    nx = du[1] * dv[2] - du[2] * dv[1]
    ny = du[2] * dv[0] - du[0] * dv[2]
    nz = du[0] * dv[1] - du[1] * dv[0]
    norm = np.sqrt(nx * nx + ny * ny + nz * nz)
    valid = z > 0
    ok = valid.copy()
    ok[:, 1:-1] &= valid[:, 2:] & valid[:, :-2]
    ok[1:-1, :] &= valid[2:, :] & valid[:-2, :]
    ok[[0, -1], :] = False
    ok[:, [0, -1]] = False
    ok &= norm > 0
    # unit length, facing the camera: against the viewing ray (x, y, 1)
    facing = nx * x + ny * y + nz
    sign = np.where(facing > 0, np.float32(-1.0), np.float32(1.0))
    scale = np.where(ok, sign / np.where(ok, norm, 1.0), 0.0).astype(np.float32)
    normals = np.stack([nx * scale, ny * scale, nz * scale], axis=-1)
    normals[0], normals[-1] = normals[1], normals[-2]
    normals[:, 0], normals[:, -1] = normals[:, 1], normals[:, -2]
    normals[~valid] = 0.0
    return normals


def incidence_angles(depth: np.ndarray, camera_matrix: np.ndarray) -> np.ndarray:
    """Angle (H, W) [rad] between each pixel's viewing ray and the surface normal (0 = head-on).

    Pixels without a normal (no reading, or a neighbour without one) get π/2 (grazing).
    """
    normals = surface_normals(depth, camera_matrix)
    x, y = pixel_rays(camera_matrix, *depth.shape)
    cosine = -(normals[..., 0] * x + normals[..., 1] * y + normals[..., 2]) / np.sqrt(x * x + y * y + 1)
    angle = np.arccos(np.clip(cosine, 0.0, 1.0))
    angle[~np.any(normals != 0, axis=-1)] = np.pi / 2
    return angle.astype(np.float32)
