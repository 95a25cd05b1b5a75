"""Which way a can candidate is turned, found by its label: the yaw about the can's axis at which
the image best matches the known label (:func:`.verify.verify_label`), on a 5° grid refined to 1°."""

from __future__ import annotations

import numpy as np

from services.vision.textured.verify import Verification, verify_label


def can_rotation(axis: np.ndarray, yaw_rad: float) -> np.ndarray:
    """Rotation (3, 3) of a can frame whose z is ``axis`` (3,) (optical frame), turned ``yaw_rad``
    about it from a reference x axis (the optical x made perpendicular to ``axis``, or y)."""
    z = np.asarray(axis, float) / np.linalg.norm(axis)
    reference = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = reference - (reference @ z) * z
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    return np.column_stack([c * x + s * y, -s * x + c * y, z])


def search_yaw(
    gray: np.ndarray,
    label_gray: np.ndarray,
    axis: np.ndarray,
    centre: np.ndarray,
    camera_matrix: np.ndarray,
    radius_m: float,
    height_m: float,
) -> tuple[np.ndarray, Verification]:
    """The rotation (3, 3) of the can (axis ``axis`` (3,), centre ``centre`` (3,) [m], optical
    frame) that best matches the label, and its :class:`~.verify.Verification`."""

    def score(yaw: float) -> tuple[float, Verification]:
        check = verify_label(gray, label_gray, can_rotation(axis, yaw), centre, camera_matrix, radius_m, height_m)
        return check.score, check

    coarse = np.deg2rad(np.arange(0.0, 360.0, 5.0))
    scores = [score(float(yaw))[0] for yaw in coarse]
    best_yaw = float(coarse[int(np.argmax(scores))])
    fine = best_yaw + np.deg2rad(np.arange(-4.0, 5.0, 1.0))
    results = [score(float(yaw)) for yaw in fine]
    i = int(np.argmax([r[0] for r in results]))
    return can_rotation(axis, float(fine[i])), results[i][1]
