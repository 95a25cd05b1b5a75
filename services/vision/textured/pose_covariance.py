"""Covariances of a can detection: position [m²] and rotation vector [rad²], both in the optical frame."""

from __future__ import annotations

import cv2
import numpy as np

from services.vision.textured.cylinder import CylinderFit, Plane

TABLETOP_TILT_SIGMA_RAD = np.deg2rad(1.0)
TABLETOP_YAW_SIGMA_RAD = np.deg2rad(2.0)
"""Nominal rotation uncertainty of a tabletop detection: the axis (the plane's normal) and the
yaw about it (the label search's 1° step, doubled); not estimated from the data."""
POSITION_FLOOR_M = 0.0005
"""Added to every position standard deviation [m] (the fits' formal errors on exact depth are tiny)."""


def pnp_rotation_covariance(
    points: np.ndarray, pixels: np.ndarray, rvec: np.ndarray, tvec: np.ndarray, camera_matrix: np.ndarray
) -> np.ndarray:
    """Covariance (3, 3) [rad²] of PnP's rotation vector, ``σ² (JᵀJ)⁻¹`` over the inliers
    (``points`` (n, 3) [m] in the can frame, ``pixels`` (n, 2) [px]), σ² from their residuals."""
    projected, jacobian = cv2.projectPoints(points, rvec, tvec, camera_matrix, None)
    residual = (projected.reshape(-1, 2) - pixels).ravel()
    j = jacobian[:, :6]
    sigma2 = float(residual @ residual) / max(len(residual) - 6, 1)
    return (sigma2 * np.linalg.pinv(j.T @ j))[:3, :3]


def position_covariance(fit: CylinderFit, axial_variance_m2: float) -> np.ndarray:
    """Covariance (3, 3) [m²] of the centre: the cylinder fit across the axis, ``axial_variance_m2``
    along it, plus :data:`POSITION_FLOOR_M` in every direction."""
    axis = fit.axis
    return fit.lateral_covariance + axial_variance_m2 * np.outer(axis, axis) + POSITION_FLOOR_M**2 * np.eye(3)


def plane_axial_variance(plane: Plane) -> float:
    """Variance [m²] of the centre's height above a fitted ``plane``: its mean's, plus 1 mm²."""
    return plane.rms_m**2 / plane.n_inliers + 0.001**2


def tabletop_rotation_covariance(rotation: np.ndarray) -> np.ndarray:
    """The nominal rotation covariance (3, 3) [rad²] of a tabletop detection whose can frame is
    ``rotation`` (3, 3) (z on the can's axis), expressed in the optical frame."""
    in_can = np.diag([TABLETOP_TILT_SIGMA_RAD**2] * 2 + [TABLETOP_YAW_SIGMA_RAD**2])
    return rotation @ in_can @ rotation.T
