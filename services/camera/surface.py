"""Geometry of a metric depth image: back-projection, surface normals, incidence angles.

Depth images are z-depth along the optical axis [m], float32, shape (H, W), in the OpenCV
optical frame (z forward, x right, y down); 0 or non-finite means no reading.
"""

from __future__ import annotations

import functools

import numpy as np


def pixel_rays(camera_matrix: np.ndarray, height: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    """Normalised image coordinates ``x = (u − cx)/fx`` and ``y = (v − cy)/fy``, each (H, W).

    ``camera_matrix`` : (3, 3) pinhole ``K`` [px]. A pixel's viewing ray is ``(x, y, 1)``.
    """
    fx, fy, cx, cy = camera_matrix[0, 0], camera_matrix[1, 1], camera_matrix[0, 2], camera_matrix[1, 2]
    x = (np.arange(width, dtype=np.float32) - np.float32(cx)) / np.float32(fx)
    y = (np.arange(height, dtype=np.float32) - np.float32(cy)) / np.float32(fy)
    return np.broadcast_to(x[None, :], (height, width)), np.broadcast_to(y[:, None], (height, width))


@functools.lru_cache(maxsize=8)
def pixel_grid(height: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    """Every pixel's column ``u`` and row ``v`` [px], each (H, W) float32 (read-only: shared)."""
    columns = np.broadcast_to(np.arange(width, dtype=np.float32)[None, :], (height, width)).copy()
    rows = np.broadcast_to(np.arange(height, dtype=np.float32)[:, None], (height, width)).copy()
    for grid in (columns, rows):
        grid.flags.writeable = False
    return columns, rows


@functools.lru_cache(maxsize=8)
def _ray_norm_sq_cached(fx: float, fy: float, cx: float, cy: float, height: int, width: int) -> np.ndarray:
    x, y = pixel_rays(np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]]), height, width)
    norm_sq = x * x + y * y + np.float32(1.0)
    norm_sq.flags.writeable = False  # shared between calls: nobody may change it
    return norm_sq


def ray_norm_sq(camera_matrix: np.ndarray, height: int, width: int) -> np.ndarray:
    """``|(x, y, 1)|² = x² + y² + 1`` (H, W) float32 of every pixel's viewing ray (read-only).

    It depends only on ``camera_matrix`` (3, 3) ``K`` [px] and the image size, so it is computed
    once per calibration and size and shared.
    """
    fx, fy, cx, cy = (
        float(v) for v in (camera_matrix[0, 0], camera_matrix[1, 1], camera_matrix[0, 2], camera_matrix[1, 2])
    )
    return _ray_norm_sq_cached(fx, fy, cx, cy, int(height), int(width))


def back_project(depth: np.ndarray, camera_matrix: np.ndarray) -> np.ndarray:
    """Points (H, W, 3) [m] in the optical frame of every pixel of ``depth`` (H, W) [m]."""
    x, y = pixel_rays(camera_matrix, *depth.shape)
    return np.stack([x * depth, y * depth, depth], axis=-1)


def _depth_gradients(depth: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Valid depth (H, W) [m] (0 = none), and its central differences per pixel along u and v."""
    z = np.where(np.isfinite(depth) & (depth > 0), depth, 0.0).astype(np.float32)
    dz_du = np.empty_like(z)  # every element is written: the interior here, the border below
    dz_dv = np.empty_like(z)
    interior_u, interior_v = dz_du[:, 1:-1], dz_dv[1:-1, :]
    np.multiply(np.subtract(z[:, 2:], z[:, :-2], out=interior_u), np.float32(0.5), out=interior_u)
    np.multiply(np.subtract(z[2:, :], z[:-2, :], out=interior_v), np.float32(0.5), out=interior_v)
    # the border: one-sided differences
    dz_du[:, 0], dz_du[:, -1] = z[:, 1] - z[:, 0], z[:, -1] - z[:, -2]
    dz_dv[0, :], dz_dv[-1, :] = z[1, :] - z[0, :], z[-1, :] - z[-2, :]
    return z, dz_du, dz_dv


def _has_normal(z: np.ndarray) -> np.ndarray:
    """Pixels (H, W, bool) whose 4-neighbours (within the image) all have a reading."""
    valid = z > 0
    ok = valid.copy()
    ok[:, 1:] &= valid[:, :-1]
    ok[:, :-1] &= valid[:, 1:]
    ok[1:, :] &= valid[:-1, :]
    ok[:-1, :] &= valid[1:, :]
    return ok


def _unnormalised_normals(depth: np.ndarray, camera_matrix: np.ndarray) -> tuple[np.ndarray, ...]:
    """``(z, nx, ny, nz, ok)``: the camera-facing normal ``∂P/∂v × ∂P/∂u`` scaled by ``fx·fy/Z``.

    For ``P = Z·(x, y, 1)`` with ``x = (u − cx)/fx``, ``y = (v − cy)/fy`` this is
    ``(fx·Z_u, fy·Z_v, −((u − cx)·Z_u + (v − cy)·Z_v + Z))``: two gradient images, no cross
    products; its dot product with the viewing ray ``(x, y, 1)`` is ``−Z`` (it faces the camera).
    """
    z, dz_du, dz_dv = _depth_gradients(depth)
    fx, fy, cx, cy = (
        np.float32(v) for v in (camera_matrix[0, 0], camera_matrix[1, 1], camera_matrix[0, 2], camera_matrix[1, 2])
    )
    height, width = z.shape
    u = np.arange(width, dtype=np.float32)[None, :] - cx
    v = np.arange(height, dtype=np.float32)[:, None] - cy
    nz = u * dz_du
    nz += v * dz_dv
    nz += z
    np.negative(nz, out=nz)
    nx = np.multiply(dz_du, fx, out=dz_du)  # the gradients become the normal's x and y, in place
    ny = np.multiply(dz_dv, fy, out=dz_dv)
    return z, nx, ny, nz, _has_normal(z)


def surface_normals(depth: np.ndarray, camera_matrix: np.ndarray) -> np.ndarray:
    """Unit normals (H, W, 3) of the surface seen in ``depth`` (H, W) [m], facing the camera.

    From the depth image's central differences (one-sided at the image border); pixels with a
    4-neighbour without reading get a zero normal.
    """
    _, nx, ny, nz, ok = _unnormalised_normals(depth, camera_matrix)
    norm = np.sqrt(nx * nx + ny * ny + nz * nz)
    scale = np.where(ok, 1.0 / np.where(ok, norm, 1.0), 0.0).astype(np.float32)
    return np.stack([nx * scale, ny * scale, nz * scale], axis=-1)


def incidence_angles(depth: np.ndarray, camera_matrix: np.ndarray) -> np.ndarray:
    """Angle (H, W) [rad] between each pixel's viewing ray and the surface normal (0 = head-on).

    ``cos θ = Z / (|n|·|(x, y, 1)|)`` with ``n`` as in :func:`surface_normals` before
    normalisation. Pixels without a normal (no reading, or a neighbour without one) get π/2.
    """
    z, nx, ny, nz, ok = _unnormalised_normals(depth, camera_matrix)
    # |n|²·|ray|², in place (the same operations in the same order as written out, fewer arrays)
    norm = np.multiply(nx, nx, out=nx)
    norm += np.multiply(ny, ny, out=ny)
    norm += np.multiply(nz, nz, out=nz)
    norm *= ray_norm_sq(camera_matrix, *z.shape)
    np.sqrt(norm, out=norm)
    cosine = np.divide(z, norm, out=np.zeros_like(z), where=ok)
    np.clip(cosine, 0.0, 1.0, out=cosine)
    return np.arccos(cosine, out=cosine)
