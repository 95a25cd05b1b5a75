"""How well a placed template explains the depth image: visible fitness, image box, covariance.

A registration is accepted only if the template, put at the estimated pose, agrees with what the
camera measured where it should be visible: of the template points that face the camera and
project onto a pixel with a depth reading, the fraction whose depth lies within a tolerance of
the reading (a point well in *front* of the reading floats in free space, a point well
*behind* it is hidden by something nearer and does not count either way). This is the
free-space check of model-based trackers; unlike ICP's own fitness it punishes a template
placed where the camera sees through it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.sim.camera import Intrinsics
from services.vision.forearm.point_cloud import transform_points

GRAZING_COSINE = 0.3
"""Template points whose normal is within ~73° of the viewing ray's opposite count as facing (silhouette points, where the colour-depth misregistration and edge loss bite, do not)."""


@dataclass(frozen=True)
class Visibility:
    """``fitness``: agreeing / usable template points; ``usable``: how many faced the camera and
    landed on a depth reading; ``pixels`` (M, 2) [px]: where the facing points project."""

    fitness: float
    usable: int
    pixels: np.ndarray


def visible_fitness(
    T_camera_forearm: np.ndarray,
    template_points_m: np.ndarray,
    template_normals: np.ndarray,
    depth: np.ndarray,
    intrinsics: Intrinsics,
    tolerance_m: float,
) -> Visibility:
    """The visible-template agreement of a pose (see the module doc).

    ``T_camera_forearm`` (4, 4); ``template_points_m``, ``template_normals`` (N, 3) in the forearm
    frame; ``depth`` (H, W) [m] (0 or NaN = no reading); ``tolerance_m`` [m].
    """
    points = transform_points(T_camera_forearm, template_points_m)
    normals = template_normals @ T_camera_forearm[:3, :3].T
    distance = np.linalg.norm(points, axis=1)
    facing = (points[:, 2] > 0.05) & (np.einsum("ij,ij->i", normals, points) < -GRAZING_COSINE * distance)
    points = points[facing]
    u = np.round(points[:, 0] / points[:, 2] * intrinsics.fx + intrinsics.cx).astype(int)
    v = np.round(points[:, 1] / points[:, 2] * intrinsics.fy + intrinsics.cy).astype(int)
    inside = (u >= 0) & (u < intrinsics.width) & (v >= 0) & (v < intrinsics.height)
    u, v, z = u[inside], v[inside], points[inside, 2]
    measured = depth[v, u]
    reading = np.isfinite(measured) & (measured > 0)
    hidden = reading & (measured < z - tolerance_m)
    usable = reading & ~hidden
    agreeing = usable & (np.abs(measured - z) <= tolerance_m)
    count = int(usable.sum())
    fitness = float(agreeing.sum() / count) if count else 0.0
    return Visibility(fitness, count, np.column_stack([u, v]))


def image_box(pixels: np.ndarray) -> tuple[float, float, float, float]:
    """``(x, y, width, height)`` [px] of the pixels (M, 2); zeros if there are none."""
    if len(pixels) == 0:
        return (0.0, 0.0, 0.0, 0.0)
    low, high = pixels.min(axis=0), pixels.max(axis=0)
    return (float(low[0]), float(low[1]), float(high[0] - low[0] + 1), float(high[1] - low[1] + 1))


def pose_covariance(
    information: np.ndarray,
    position_m: np.ndarray,
    rmse_m: float,
    floor_m: float,
    points_per_patch: float = 1.0,
    systematic_position_m: float = 0.0,
    systematic_rotation_rad: float = 0.0,
) -> np.ndarray:
    """Covariance (6, 6) of ``[x, y, z, rx, ry, rz]`` (object position, then a left rotation vector,
    optical frame) from ICP's information matrix, plus what ICP cannot see.

    ``information`` (6, 6): Open3D's ``get_information_matrix_from_point_clouds``, of the left
    perturbation ``ξ = [ω, δt]`` of ``T_camera_forearm`` (``p' = (I + [ω]×)p + δt``) per unit
    residual variance; it is scaled by ``σ² = max(rmse_m, floor_m)²`` [m²] and by
    ``points_per_patch`` (neighbouring depth pixels share their errors, so only one point per
    patch is an independent measurement). The object's origin ``position_m`` (3,) moves by
    ``δt + ω × t``, hence ``J = [[−[t]×, I], [I, 0]]``. ``systematic_position_m`` [m] and
    ``systematic_rotation_rad`` [rad] add isotropic terms for errors common to every point (the
    colour-depth misregistration of the sensor, a template that is not the user's exact shape).
    """
    if not np.isfinite(rmse_m) or not np.all(np.isfinite(information)):
        return np.eye(6)  # no correspondences: 1 m² and 1 rad², i.e. nothing known
    sigma_sq = max(rmse_m, floor_m) ** 2 * points_per_patch
    regularised = information + np.eye(6) * (1e-9 + 1e-9 * np.trace(information))
    covariance_xi = sigma_sq * np.linalg.inv(regularised)
    t = np.asarray(position_m, float)
    skew = np.array([[0.0, -t[2], t[1]], [t[2], 0.0, -t[0]], [-t[1], t[0], 0.0]])
    jacobian = np.block([[-skew, np.eye(3)], [np.eye(3), np.zeros((3, 3))]])
    out = jacobian @ covariance_xi @ jacobian.T
    out += np.diag([systematic_position_m**2] * 3 + [systematic_rotation_rad**2] * 3)
    return 0.5 * (out + out.T)
