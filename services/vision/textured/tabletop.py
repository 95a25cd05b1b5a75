"""Can-sized things standing on a plane, found in the depth image alone.

Where the label has few SIFT features (its plainer side, or a can more than a metre away), the
depth still shows a can: the support plane (table top, floor) is found by RANSAC on a subsampled
point cloud, points a little above it are grouped by connected components on the image grid,
and every group whose footprint and height fit the can becomes a candidate. The cylinder of the
can's radius, its axis along the plane's normal, is fitted to the group's full-resolution points.
Which way the can is turned, and whether it is the can at all, is left to the label
(:mod:`.label_search`). Points in the camera's optical frame [m]; the camera is assumed to look
down on the plane (normals are turned towards it).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from services.sim.camera import Intrinsics
from services.vision.textured.cylinder import CylinderFit, Plane, fit_cylinder_axis, fit_plane, lift

GRID_STEP_PX = 4
"""The point cloud is subsampled every this many pixels to find planes and groups."""


@dataclass(frozen=True)
class TabletopCandidate:
    """A can-sized group on ``plane``: its ``box`` ``(x, y, w, h)`` [px], the cylinder ``fit``
    (axis along the plane's normal, turned towards the camera), and ``centre`` (3,) [m] half a
    can's height above the plane on that axis."""

    box: tuple[int, int, int, int]
    plane: Plane
    fit: CylinderFit
    centre: np.ndarray


def find_tabletop_cans(
    depth: np.ndarray,
    intrinsics: Intrinsics,
    radius_m: float,
    height_m: float,
    region: tuple[int, int, int, int] | None = None,
    max_planes: int = 3,
    seed: int = 0,
) -> list[TabletopCandidate]:
    """Can candidates in metric z-``depth`` (H, W) [m] (only inside ``region`` (x, y, w, h) if
    given), on up to ``max_planes`` planes, nearest first."""
    k = intrinsics
    x0, y0, w, h = region if region is not None else (0, 0, k.width, k.height)
    ys, xs = np.mgrid[y0 : y0 + h : GRID_STEP_PX, x0 : x0 + w : GRID_STEP_PX]
    grid_depth = depth[ys, xs]
    valid = np.isfinite(grid_depth) & (grid_depth > 0.05) & (grid_depth < 4.0)
    if valid.sum() < 50:
        return []
    pixels = np.column_stack([xs[valid], ys[valid]])
    depth_edges = _depth_edges(np.where(valid, grid_depth, np.inf))
    points = lift(depth, pixels, k.fx, k.fy, k.cx, k.cy)
    remaining = np.ones(len(points), bool)
    candidates: list[TabletopCandidate] = []
    for i in range(max_planes):
        if remaining.sum() < 100:
            break
        plane = fit_plane(points[remaining], threshold_m=0.01, iterations=150, seed=seed + i)
        if plane is None or plane.n_inliers < 100:
            break
        normal, offset = (plane.normal, plane.offset_m) if plane.offset_m < 0 else (-plane.normal, -plane.offset_m)
        plane = Plane(normal, offset, plane.rms_m, plane.n_inliers)  # normal towards the camera (offset < 0)
        height_above = points @ normal - offset
        remaining &= np.abs(height_above) > 0.01
        above = np.zeros(grid_depth.shape, np.uint8)
        above[valid] = ((height_above > 0.008) & (height_above < height_m + 0.02)).astype(np.uint8)
        above[depth_edges] = 0  # a can in front of another is a group of its own
        n_labels, labels, stats, _ = cv2.connectedComponentsWithStats(above, connectivity=8)
        flat_index = np.flatnonzero(valid.ravel())
        for label in range(1, n_labels):
            if stats[label, cv2.CC_STAT_AREA] < 6:
                continue
            members = np.isin(flat_index, np.flatnonzero(labels.ravel() == label))
            group = points[members]
            along = group @ normal - offset
            footprint = group - np.outer(along, normal)
            spread = float(np.max(np.linalg.norm(footprint - footprint.mean(axis=0), axis=1)))
            if spread > 2.5 * radius_m or not 0.5 * height_m < along.max() < height_m + 0.02:
                continue
            candidate = _candidate(depth, k, plane, pixels[members], radius_m, height_m)
            if candidate is not None:
                candidates.append(candidate)
    candidates.sort(key=lambda c: float(np.linalg.norm(c.centre)))
    return candidates


def _depth_edges(grid_depth: np.ndarray, jump_m: float = 0.025) -> np.ndarray:
    """Grid cells (bool, grid shape) whose depth differs from a 4-neighbour's by more than ``jump_m``."""
    edges = np.zeros(grid_depth.shape, bool)
    with np.errstate(invalid="ignore"):
        dx = np.abs(np.diff(grid_depth, axis=1)) > jump_m
        dy = np.abs(np.diff(grid_depth, axis=0)) > jump_m
    edges[:, 1:] |= dx
    edges[:, :-1] |= dx
    edges[1:, :] |= dy
    edges[:-1, :] |= dy
    return edges


def _candidate(depth, k: Intrinsics, plane: Plane, grid_pixels: np.ndarray, radius_m: float, height_m: float):
    gx0, gy0 = grid_pixels.min(axis=0)
    gx1, gy1 = grid_pixels.max(axis=0)
    pad = GRID_STEP_PX + 2
    x0, y0 = max(int(gx0) - pad, 0), max(int(gy0) - pad, 0)
    x1, y1 = min(int(gx1) + pad, k.width - 1), min(int(gy1) + pad, k.height - 1)
    ys, xs = np.mgrid[y0 : y1 + 1, x0 : x1 + 1]
    d = depth[ys, xs]
    ok = np.isfinite(d) & (d > 0)
    pts = lift(depth, np.column_stack([xs[ok], ys[ok]]), k.fx, k.fy, k.cx, k.cy)
    along = pts @ plane.normal - plane.offset_m
    side = pts[(along > 0.012) & (along < height_m - 0.01)]
    if len(side) < 15:
        return None
    surface = np.median(side, axis=0)
    ray = surface / np.linalg.norm(surface)
    across = ray - (ray @ plane.normal) * plane.normal
    start = surface + radius_m * across / max(float(np.linalg.norm(across)), 1e-9)
    fit = fit_cylinder_axis(side, plane.normal, radius_m, start)
    if fit is None or fit.rms_m > 0.004:
        return None
    s = plane.offset_m - plane.normal @ fit.axis_point
    centre = fit.axis_point + (s + height_m / 2) * plane.normal
    w, h = x1 - x0 + 1, y1 - y0 + 1
    return TabletopCandidate((x0, y0, w, h), plane, fit, centre)
