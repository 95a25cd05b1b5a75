"""Checks of an RGB-D frame before vision uses it: each returns the reason it cannot be used.

A frame that fails is not processed (no detection comes from it); the caller logs the reason.
Depth pixels that are 0 or NaN are *no reading* (0 as OpenNI and ROS ``16UC1`` report it, NaN
as ROS ``32FC1`` does) and are not a reason to reject a frame; infinite or negative depth is.
"""

from __future__ import annotations

import numpy as np

from services.sim.camera import Intrinsics


def calibration_problem(intrinsics: Intrinsics | None) -> str | None:
    """Why ``intrinsics`` cannot be used (missing, non-finite, non-positive focal length), or ``None``."""
    if intrinsics is None:
        return "no camera calibration yet (sim/camera/info): cannot compute a pose without intrinsics"
    values = np.array([intrinsics.fx, intrinsics.fy, intrinsics.cx, intrinsics.cy], float)
    if not np.all(np.isfinite(values)) or intrinsics.fx <= 0 or intrinsics.fy <= 0:
        return f"camera calibration unusable: fx, fy must be finite and > 0, got {values.tolist()}"
    if intrinsics.width <= 0 or intrinsics.height <= 0:
        return f"camera calibration unusable: image size {intrinsics.width}x{intrinsics.height}"
    return None


def rgb_problem(rgb: object, intrinsics: Intrinsics) -> str | None:
    """Why ``rgb`` is not an rgb8 image (uint8, (H, W, 3)) of the calibrated size, or ``None``."""
    expected = (intrinsics.height, intrinsics.width, 3)
    if not isinstance(rgb, np.ndarray):
        return f"rgb image must be a numpy array, got {type(rgb).__name__}"
    if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
        return f"rgb image must be rgb8 (uint8, shape (H, W, 3)), got {rgb.dtype} with shape {rgb.shape}"
    if rgb.shape != expected:
        return f"rgb image is {rgb.shape[1]}x{rgb.shape[0]} but the calibration is for {expected[1]}x{expected[0]}"
    return None


def depth_problem(depth: object, intrinsics: Intrinsics) -> str | None:
    """Why ``depth`` is not a metric float depth image of the calibrated size, or ``None``
    (``None`` for no depth at all: the pipeline then works from the colour image alone)."""
    if depth is None:
        return None
    expected = (intrinsics.height, intrinsics.width)
    if not isinstance(depth, np.ndarray) or depth.dtype.kind != "f":
        kind = f"{depth.dtype}" if isinstance(depth, np.ndarray) else type(depth).__name__
        return f"depth image must be float metres (32FC1), got {kind}"
    if depth.shape != expected:
        return f"depth image has shape {depth.shape} but the calibration is for {expected} (H, W)"
    if np.isinf(depth).any() or (depth < 0).any():
        return "depth image has infinite or negative values (expected metres, with 0 or NaN for no reading)"
    return None
