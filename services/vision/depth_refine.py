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
    (x0, y0), (x1, y1), (x2, y2), (x3, y3) = np.asarray(corners_px, float).tolist()
    # homogeneous lines through the diagonals (p0 × p2, p1 × p3), then their crossing (plain
    # floats: numpy's cross on 3-vectors costs more than the arithmetic)
    a0, b0, c0 = y0 - y2, x2 - x0, x0 * y2 - y0 * x2
    a1, b1, c1 = y1 - y3, x3 - x1, x1 * y3 - y1 * x3
    w = a0 * b1 - b0 * a1
    if abs(w) < 1e-12:
        raise ValueError(f"the quad {np.asarray(corners_px).tolist()} has parallel diagonals")
    return np.array([(b0 * c1 - c0 * b1) / w, (c0 * a1 - a0 * c1) / w])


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


WIRE_DEPTH_STEP_M = 0.001
"""Depth on the wire is whole millimetres (``services.image_codec``)."""


def snap_to_disparity_lattice(z_m: np.ndarray, disparity_per_inverse_m: float) -> np.ndarray:
    """Depths ``z_m`` (n,) [m] moved back onto the structured-light sensor's depth lattice
    ``Z = 1/(k·d)`` (integer disparity ``d``, ``k`` = ``disparity_per_inverse_m``), undoing the
    wire's rounding to millimetres.

    Why: the sensor's depth comes in steps of ``k·Z²`` (2.85 mm at 1 m), and a marker spans only
    a few of them; rounding each step to the millimetre shifts it by a fixed amount in ±0.5 mm,
    and over a few steps those shifts do not average out: they tilt the fitted plane (the head
    turning in ``benchmarks/vision_markers.py --wire``: rotation p95 1.04-1.06° off the bus,
    0.81° on the sensor's own values). Where the lattice's step is larger than the millimetre
    (with a 20 % margin: beyond 0.65 m at this ``k``), so that half a step exceeds the
    rounding's ±0.5 mm, the nearest lattice value is the sensor's reading exactly; nearer, and wherever the nearest lattice value is farther than the
    rounding could have moved a reading (a sensor without this lattice), the value is kept."""
    z = np.asarray(z_m, float)
    disparity = np.rint(1.0 / (disparity_per_inverse_m * z))
    snapped = 1.0 / (disparity_per_inverse_m * np.maximum(disparity, 1.0))
    unambiguous = disparity_per_inverse_m * z**2 > 1.2 * WIRE_DEPTH_STEP_M
    on_lattice = np.abs(snapped - z) <= 0.5 * WIRE_DEPTH_STEP_M + 1e-6
    return np.where(unambiguous & on_lattice, snapped, z)


def marker_plane(
    depth_m: np.ndarray,
    camera_matrix: np.ndarray,
    corners_px: np.ndarray,
    shrink: float,
    min_points: int,
    disparity_per_inverse_m: float | None = None,
) -> PlaneFit | None:
    """The plane of the valid depth pixels (``depth_m`` (H, W) [m], 0 or NaN = none) inside the
    marker quad ``corners_px`` (4, 2) shrunk by ``shrink``; ``None`` with fewer than
    ``min_points`` valid pixels. With ``disparity_per_inverse_m`` the depths are first put back
    on the sensor's lattice (:func:`snap_to_disparity_lattice`)."""
    rows, cols = quad_pixels(corners_px, depth_m.shape, shrink)
    z = depth_m[rows, cols].astype(float)
    valid = np.isfinite(z) & (z > 0)
    if valid.sum() < max(min_points, 3):
        return None
    rows, cols, z = rows[valid], cols[valid], z[valid]
    if disparity_per_inverse_m is not None:
        z = snap_to_disparity_lattice(z, disparity_per_inverse_m)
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
