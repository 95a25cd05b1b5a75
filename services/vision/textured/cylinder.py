"""Depth priors on the can's pose: the table plane it stands on and a cylinder of known radius.

Both work on points lifted from the depth image into the camera's optical frame (OpenCV: z
forward, x right, y down) [m]. The table plane gives the can's axis (its normal) and the height of
its centre (half the can's height above it); the cylinder of the can's radius, fitted to the
depth points of its visible side, gives the axis's position across the view ray, which is where
PnP on a small can is weakest.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares


@dataclass(frozen=True)
class Plane:
    """Points ``x`` with ``normal · x = offset_m``; ``normal`` (3,) unit, ``rms_m`` the inliers'
    residual [m], ``n_inliers`` how many points support it."""

    normal: np.ndarray
    offset_m: float
    rms_m: float
    n_inliers: int


@dataclass(frozen=True)
class CylinderFit:
    """The axis line through ``axis_point`` (3,) [m] along ``axis`` (3,) unit; ``lateral_covariance``
    (3, 3) [m²] of ``axis_point`` across the axis (rank 2), ``rms_m`` the residual of the inliers."""

    axis_point: np.ndarray
    axis: np.ndarray
    lateral_covariance: np.ndarray
    rms_m: float
    n_inliers: int


def lift(depth: np.ndarray, pixels: np.ndarray, fx: float, fy: float, cx: float, cy: float) -> np.ndarray:
    """3-D points (n, 3) [m] of integer ``pixels`` (n, 2) (x, y) of metric z-``depth`` (H, W)."""
    z = depth[pixels[:, 1], pixels[:, 0]].astype(float)
    return np.column_stack([(pixels[:, 0] - cx) / fx * z, (pixels[:, 1] - cy) / fy * z, z])


def fit_plane(points: np.ndarray, threshold_m: float = 0.004, iterations: int = 200, seed: int = 0) -> Plane | None:
    """RANSAC plane through ``points`` (n, 3) [m] (inliers within ``threshold_m``), refined by
    least squares on its inliers; ``None`` with fewer than 20 points or inliers."""
    if len(points) < 20:
        return None
    rng = np.random.default_rng(seed)
    # score every hypothesis at once on at most 400 of the points
    scored = points[rng.choice(len(points), min(len(points), 400), replace=False)]
    samples = points[rng.integers(0, len(points), (iterations, 3))]
    normals = np.cross(samples[:, 1] - samples[:, 0], samples[:, 2] - samples[:, 0])
    norms = np.linalg.norm(normals, axis=1)
    good = norms > 1e-9
    if not good.any():
        return None
    normals = normals[good] / norms[good, None]
    offsets = np.sum(normals * samples[good, 0], axis=1)
    support = (np.abs(scored @ normals.T - offsets) < threshold_m).sum(axis=0)
    winner = int(np.argmax(support))
    best = np.abs(points @ normals[winner] - offsets[winner]) < threshold_m
    if best.sum() < 20:
        return None
    inlier_points = points[best]
    centre = inlier_points.mean(axis=0)
    normal = np.linalg.svd(inlier_points - centre, full_matrices=False)[2][2]
    residual = (inlier_points - centre) @ normal
    return Plane(normal, float(normal @ centre), float(np.sqrt(np.mean(residual**2))), int(best.sum()))


def fit_cylinder_axis(
    points: np.ndarray, axis: np.ndarray, radius_m: float, initial_point: np.ndarray, inlier_m: float = 0.006
) -> CylinderFit | None:
    """Position of the axis (direction ``axis`` (3,), fixed) of the cylinder of radius ``radius_m``
    [m] through ``points`` (n, 3) [m], starting from ``initial_point`` (3,) [m]; a robust (soft-L1)
    fit, then a least-squares fit on the points within ``inlier_m`` of the surface. ``None`` with
    fewer than 15 inliers."""
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    e1 = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    basis = np.column_stack([e1, e2])
    c0 = np.asarray(initial_point, float)

    def residual(ab: np.ndarray, pts: np.ndarray) -> np.ndarray:
        d = pts - (c0 + basis @ ab)
        radial = d - np.outer(d @ axis, axis)
        return np.linalg.norm(radial, axis=1) - radius_m

    if len(points) < 15:
        return None
    if len(points) > 400:  # an evenly thinned subset fits as well, faster
        points = points[np.linspace(0, len(points) - 1, 400).astype(int)]
    robust = least_squares(residual, np.zeros(2), args=(points,), loss="soft_l1", f_scale=0.002)
    inliers = np.abs(residual(robust.x, points)) < inlier_m
    if inliers.sum() < 15:
        return None
    final = least_squares(residual, robust.x, args=(points[inliers],))
    r = final.fun
    dof = max(int(inliers.sum()) - 2, 1)
    sigma2 = float(r @ r) / dof
    jtj = final.jac.T @ final.jac
    cov2 = sigma2 * np.linalg.pinv(jtj)
    return CylinderFit(
        axis_point=c0 + basis @ final.x,
        axis=axis,
        lateral_covariance=basis @ cov2 @ basis.T,
        rms_m=float(np.sqrt(np.mean(r**2))),
        n_inliers=int(inliers.sum()),
    )


def closest_point_on_line_to_ray(line_point: np.ndarray, line_dir: np.ndarray, ray_dir: np.ndarray) -> np.ndarray:
    """The point of the line (``line_point`` (3,), unit ``line_dir`` (3,)) nearest the ray from the
    camera centre (origin) along ``ray_dir`` (3,)."""
    r = np.asarray(ray_dir, float) / np.linalg.norm(ray_dir)
    u = np.asarray(line_dir, float)
    b = float(u @ r)
    denom = 1.0 - b * b
    if denom < 1e-6:  # the axis points at the camera: any point will do
        return np.asarray(line_point, float)
    w = np.asarray(line_point, float)
    s = (b * float(r @ w) - float(u @ w)) / denom
    return w + s * u
