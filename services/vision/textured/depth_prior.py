"""The depth priors applied to a PnP pose of the can: table plane and cylinder of known radius.

The table plane is fitted by RANSAC to the depth around the can's foot; if its normal is within
20° of the PnP axis and the PnP centre is half a can (± 4 cm) above it, it gives the axis and
the height. A cylinder of the can's radius with its axis along that direction, fitted to the
depth points inside the outline, fixes the position across the view ray. The centre is where
the axis meets the table plus half the can's height; without a table, the point of the axis
nearest the PnP view ray. All in the camera's optical frame [m].
"""

from __future__ import annotations

import cv2
import numpy as np

from services.sim.camera import Intrinsics
from services.vision.textured.cylinder import closest_point_on_line_to_ray, fit_cylinder_axis, fit_plane, lift
from services.vision.textured.outline import Box, outline_mask
from services.vision.textured.pose_covariance import plane_axial_variance, position_covariance

NO_TABLE_AXIAL_SIGMA_M = 0.005
"""Nominal uncertainty [m] along the axis of a can not on a table (from PnP's view ray)."""


def refine_with_depth(
    depth: np.ndarray,
    intrinsics: Intrinsics,
    rotation: np.ndarray,
    t: np.ndarray,
    box: Box,
    radius_m: float,
    height_m: float,
    max_shift_m: float,
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, str] | str:
    """``(position (3,) [m], axis (3,), position covariance (3, 3) [m²], prior name)`` for the
    PnP pose ``rotation`` (3, 3), ``t`` (3,) [m] with outline ``box``, or why the depth refuses it."""
    k = intrinsics
    outline = outline_mask(rotation, t, k, radius_m, height_m)
    side = cv2.erode(outline, np.ones((5, 5), np.uint8))
    valid = np.isfinite(depth) & (depth > 0)
    ys, xs = np.nonzero(side.astype(bool) & valid & (np.abs(depth - t[2]) < 0.15))
    if len(xs) < 15:
        return f"{len(xs)} valid depth points on the can, expected at least 15"
    can_points = lift(depth, np.column_stack([xs, ys]), k.fx, k.fy, k.cx, k.cy)
    pnp_axis = rotation[:, 2]
    bottom = t - pnp_axis * height_m / 2
    # the table around the can's foot
    x, y, w, h = box
    ring = np.zeros_like(outline)
    ring[max(y + h // 2, 0) : min(y + h + h // 2, k.height), max(x - w, 0) : min(x + 2 * w, k.width)] = 1
    ring[cv2.dilate(outline, np.ones((7, 7), np.uint8)).astype(bool)] = 0
    ys, xs = np.nonzero(ring.astype(bool) & valid)
    plane = None
    if len(xs) >= 20:
        table_points = lift(depth, np.column_stack([xs, ys]), k.fx, k.fy, k.cx, k.cy)
        table_points = table_points[np.linalg.norm(table_points - bottom, axis=1) < 0.25]
        plane = fit_plane(table_points, seed=seed)
    axis, prior = pnp_axis, "cylinder"
    if plane is not None:
        normal = plane.normal if plane.normal @ pnp_axis > 0 else -plane.normal
        height_above = float(normal @ t - (plane.offset_m if plane.normal @ pnp_axis > 0 else -plane.offset_m))
        if normal @ pnp_axis > np.cos(np.deg2rad(20)) and abs(height_above - height_m / 2) < 0.04:
            axis, prior = normal, "table+cylinder"
        else:
            plane = None
    # start the cylinder on the far side of the measured surface, one radius deep
    surface = np.median(can_points, axis=0)
    ray = surface / np.linalg.norm(surface)
    start = surface + radius_m * (ray - (ray @ axis) * axis) / max(np.linalg.norm(ray - (ray @ axis) * axis), 1e-9)
    fit = fit_cylinder_axis(can_points, axis, radius_m, start)
    if fit is None:
        return "the cylinder did not fit the depth points on the can"
    if plane is not None:
        offset = plane.offset_m if plane.normal @ pnp_axis > 0 else -plane.offset_m
        # the axis meets the table at its foot; the centre is half a can above it
        s = (offset - axis @ fit.axis_point) / float(axis @ axis)
        position = fit.axis_point + (s + height_m / 2) * axis
        axial_var = plane_axial_variance(plane)
    else:
        position = closest_point_on_line_to_ray(fit.axis_point, axis, t)
        axial_var = NO_TABLE_AXIAL_SIGMA_M**2
    if np.linalg.norm(position - t) > max_shift_m:
        return f"depth moved the PnP position by {np.linalg.norm(position - t):.3f} m, more than {max_shift_m} m"
    return position, axis, position_covariance(fit, axial_var), prior


def align_axis(rotation: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """``rotation`` turned by the smallest rotation that takes its z column onto ``axis`` (3,)."""
    z = rotation[:, 2]
    v = np.cross(z, axis)
    s, c = np.linalg.norm(v), float(z @ axis)
    if s < 1e-12:
        return rotation
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    turn = np.eye(3) + vx + vx @ vx * ((1 - c) / s**2)
    return turn @ rotation
