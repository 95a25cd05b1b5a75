"""Depth fusion for a planar marker: fit a plane to the depth pixels inside the marker's image
quad, then intersect the viewing ray of the marker centre with it.

Why: a marker 8 cm wide at 1.0-1.3 m spans 35-45 pixels, so the four corners pin its distance
(from its apparent size) only to ~1-2 % and its tilt to several degrees, while the ~1000 depth
pixels on its face pin the plane to a fraction of a millimetre and of a degree. The ray of the
centre (the intersection of the quad's diagonals, exact under perspective) fixes where on that
plane the marker is. Points are in the camera optical frame (z forward, x right, y down) [m].
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

MAD_TO_SIGMA = 1.4826
"""σ of a normal distribution per unit of median absolute deviation."""


@dataclass(frozen=True)
class PlaneFit:
    """A plane ``normal · X = offset_m`` in the optical frame, fitted to ``n_points`` points.

    ``normal`` (3,) unit, facing the camera (``normal · centroid < 0``); ``centroid`` (3,) [m];
    ``residual_rms_m`` the inliers' distance RMS [m]; ``in_plane_spread_m`` (2,) the inliers' σ
    along the plane's two principal directions [m] (how well the tilt is constrained).
    """

    normal: np.ndarray
    offset_m: float
    centroid: np.ndarray
    residual_rms_m: float
    n_points: int
    in_plane_spread_m: np.ndarray

    def tilt_std_rad(self) -> np.ndarray:
        """σ (2,) [rad] of the normal's tilt about the two in-plane directions (least squares)."""
        return self.residual_rms_m / (np.sqrt(self.n_points) * np.maximum(self.in_plane_spread_m, 1e-9))

    def offset_std_m(self) -> float:
        """σ [m] of the plane's position along its normal at the centroid."""
        return self.residual_rms_m / float(np.sqrt(self.n_points))


def quad_centre(corners_px: np.ndarray) -> np.ndarray:
    """Image (2,) [px] of a planar square's centre: where the diagonals of ``corners_px`` (4, 2)
    [px, in order round the square] cross (perspective keeps lines and incidence)."""
    p0, p1, p2, p3 = (np.append(c, 1.0) for c in np.asarray(corners_px, float))
    centre = np.cross(np.cross(p0, p2), np.cross(p1, p3))
    if abs(centre[2]) < 1e-12:
        raise ValueError(f"the quad {np.asarray(corners_px).tolist()} has parallel diagonals")
    return centre[:2] / centre[2]


def quad_pixels(corners_px: np.ndarray, shape: tuple[int, int], shrink: float) -> tuple[np.ndarray, np.ndarray]:
    """Rows and columns (each (n,)) of the pixels inside ``corners_px`` (4, 2) [px] shrunk by
    ``shrink`` (0-1) about its centre, inside an image of ``shape`` (H, W)."""
    corners = np.asarray(corners_px, float)
    centre = quad_centre(corners)
    shrunk = centre + shrink * (corners - centre)
    x0, y0 = np.floor(shrunk.min(axis=0)).astype(int)
    x1, y1 = np.ceil(shrunk.max(axis=0)).astype(int)
    x0, y0 = max(x0, 0), max(y0, 0)
    x1, y1 = min(x1, shape[1] - 1), min(y1, shape[0] - 1)
    if x1 < x0 or y1 < y0:
        return np.zeros(0, int), np.zeros(0, int)
    mask = np.zeros((y1 - y0 + 1, x1 - x0 + 1), np.uint8)
    cv2.fillConvexPoly(mask, np.round((shrunk - [x0, y0]) * 16).astype(np.int32), 1, lineType=cv2.LINE_8, shift=4)
    rows, cols = np.nonzero(mask)
    return rows + y0, cols + x0


def fit_plane(points_m: np.ndarray, outlier_sigmas: float = 3.0, iterations: int = 3) -> PlaneFit:
    """Least-squares plane through ``points_m`` (n, 3) [m], n ≥ 3, refitted ``iterations`` times
    without the points farther than ``outlier_sigmas`` robust σ (median absolute deviation).

    The first fit already leaves out points far in depth from the median (another surface
    seen through or in front of the marker, e.g. a hand): ``|z − median z| > outlier_sigmas``
    robust σ of z, at least 1 cm.
    """
    points = np.asarray(points_m, float)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) < 3:
        raise ValueError(f"fit_plane needs (n >= 3, 3) points, got shape {points.shape}")
    depth_offset = np.abs(points[:, 2] - np.median(points[:, 2]))
    inliers = depth_offset <= max(outlier_sigmas * MAD_TO_SIGMA * float(np.median(depth_offset)), 0.01)
    if inliers.sum() < 3:
        inliers = np.ones(len(points), bool)
    for _ in range(iterations + 1):
        selected = points[inliers]
        centroid = selected.mean(axis=0)
        _, singular, axes = np.linalg.svd(selected - centroid, full_matrices=False)
        normal = axes[2]
        distance = (points - centroid) @ normal
        sigma = MAD_TO_SIGMA * np.median(np.abs(distance[inliers])) + 1e-5
        updated = np.abs(distance) <= outlier_sigmas * sigma
        if updated.sum() < 3 or np.array_equal(updated, inliers):
            break
        inliers = updated
    if normal @ centroid > 0:
        normal = -normal
    residual = distance[inliers]
    spread = singular[:2] / np.sqrt(max(len(selected), 1))
    return PlaneFit(
        normal=normal,
        offset_m=float(normal @ centroid),
        centroid=centroid,
        residual_rms_m=float(np.sqrt(np.mean(residual**2))),
        n_points=int(inliers.sum()),
        in_plane_spread_m=spread,
    )


def marker_plane(
    depth_m: np.ndarray, camera_matrix: np.ndarray, corners_px: np.ndarray, shrink: float, min_points: int
) -> PlaneFit | None:
    """The plane of the valid depth pixels (``depth_m`` (H, W) [m], 0 or NaN = none) inside the
    marker quad ``corners_px`` (4, 2) shrunk by ``shrink``; ``None`` with fewer than
    ``min_points`` valid pixels."""
    rows, cols = quad_pixels(corners_px, depth_m.shape, shrink)
    z = depth_m[rows, cols].astype(float)
    valid = np.isfinite(z) & (z > 0)
    if valid.sum() < max(min_points, 3):
        return None
    rows, cols, z = rows[valid], cols[valid], z[valid]
    fx, fy, cx, cy = camera_matrix[0, 0], camera_matrix[1, 1], camera_matrix[0, 2], camera_matrix[1, 2]
    points = np.column_stack([(cols - cx) / fx * z, (rows - cy) / fy * z, z])
    return fit_plane(points)


def intersect_ray(plane: PlaneFit, pixel_px: np.ndarray, camera_matrix: np.ndarray) -> np.ndarray | None:
    """Where the viewing ray of ``pixel_px`` (2,) [px] meets ``plane``: (3,) [m], or ``None`` if
    the ray is (nearly) parallel to the plane or the plane lies behind the camera."""
    ray = np.linalg.solve(camera_matrix, np.array([pixel_px[0], pixel_px[1], 1.0]))
    along = float(plane.normal @ ray)
    if abs(along) < 1e-6:
        return None
    scale = plane.offset_m / along
    return scale * ray if scale > 0 else None
