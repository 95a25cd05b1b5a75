"""Checks on a camera frame before it reaches the detector: the reason it cannot be used, or ``None``."""

from __future__ import annotations

import numpy as np

from services.sim.camera import Intrinsics

MIN_VALID_DEPTH_FRACTION = 0.05
"""A depth image with fewer valid pixels (finite, positive) than this is refused as a whole."""


def frame_problem(rgb: object, depth: object, intrinsics: Intrinsics | None) -> str | None:
    """Why ``rgb`` (uint8, (H, W, 3)) and ``depth`` (float, (H, W) [m]) of a camera with
    ``intrinsics`` cannot be used, or ``None`` if they can. Missing depth pixels (NaN, 0, inf) are
    allowed, as a real sensor has them, unless nearly the whole image is missing."""
    if intrinsics is None:
        return "no camera calibration: expected the intrinsics of the camera the frame comes from"
    expected = (intrinsics.height, intrinsics.width)
    if not isinstance(rgb, np.ndarray):
        return f"rgb image is a {type(rgb).__name__}, expected a numpy array of shape {(*expected, 3)}"
    if rgb.dtype != np.uint8:
        return f"rgb image has dtype {rgb.dtype}, expected uint8 (rgb8 encoding)"
    if rgb.shape != (*expected, 3):
        return f"rgb image has shape {rgb.shape}, expected {(*expected, 3)} (rgb8 at the calibrated size)"
    if not isinstance(depth, np.ndarray):
        return f"depth image is a {type(depth).__name__}, expected a numpy array of shape {expected}"
    if depth.dtype.kind != "f":
        return f"depth image has dtype {depth.dtype}, expected float32 metres (32FC1 encoding)"
    if depth.shape != expected:
        return f"depth image has shape {depth.shape}, expected {expected} (the colour image's size)"
    valid = np.isfinite(depth) & (depth > 0)
    fraction = float(valid.mean())
    if fraction < MIN_VALID_DEPTH_FRACTION:
        return (
            f"depth image has only {100 * fraction:.1f} % valid pixels (finite, > 0), "
            f"expected at least {100 * MIN_VALID_DEPTH_FRACTION:.0f} %"
        )
    return None
