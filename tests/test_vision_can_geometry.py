"""The pure geometry of the can pipeline on synthetic data: plane, cylinder, ray, proposals, yaw."""

from __future__ import annotations

import numpy as np

from services.vision.textured.cylinder import closest_point_on_line_to_ray, fit_cylinder_axis, fit_plane
from services.vision.textured.label_search import can_rotation
from services.vision.textured.proposals import propose_windows

RADIUS = 0.033


def cylinder_front(centre: np.ndarray, axis: np.ndarray, n: int, noise_m: float, seed: int) -> np.ndarray:
    """Points (n, 3) [m] on the half of a cylinder about ``axis`` through ``centre`` facing the origin."""
    rng = np.random.default_rng(seed)
    axis = axis / np.linalg.norm(axis)
    towards = -centre - (-centre @ axis) * axis
    e1 = towards / np.linalg.norm(towards)
    e2 = np.cross(axis, e1)
    phi = rng.uniform(-np.pi / 2.5, np.pi / 2.5, n)
    along = rng.uniform(-0.05, 0.05, n)
    radial = np.outer(np.cos(phi), e1) + np.outer(np.sin(phi), e2)
    return centre + RADIUS * radial + np.outer(along, axis) + rng.normal(0, noise_m, (n, 3))


def test_the_cylinder_axis_is_found_from_its_visible_half_and_a_guess_3_cm_off() -> None:
    centre, axis = np.array([0.1, 0.2, 0.9]), np.array([0.0, -0.8, 0.6])
    points = cylinder_front(centre, axis, 500, noise_m=0.0005, seed=0)
    fit = fit_cylinder_axis(points, axis, RADIUS, centre + np.array([0.02, 0.0, -0.02]))
    assert fit is not None
    offset = fit.axis_point - centre
    lateral = offset - (offset @ fit.axis) * fit.axis
    assert np.linalg.norm(lateral) < 0.0005, f"axis {1000 * np.linalg.norm(lateral):.2f} mm off"
    # the covariance is across the axis only (rank 2) and small
    assert abs(fit.axis @ fit.lateral_covariance @ fit.axis) < 1e-12
    assert 0 < np.trace(fit.lateral_covariance) < 1e-6


def test_a_cylinder_of_another_radius_leaves_a_large_residual() -> None:
    points = cylinder_front(np.array([0.0, 0.0, 1.0]), np.array([0.0, -1.0, 0.0]), 300, 0.0003, seed=1)
    right = fit_cylinder_axis(points, np.array([0.0, -1.0, 0.0]), RADIUS, np.array([0.0, 0.0, 1.0]))
    wrong = fit_cylinder_axis(points, np.array([0.0, -1.0, 0.0]), 2 * RADIUS, np.array([0.0, 0.0, 1.0]))
    assert right is not None and right.rms_m < 0.0005
    assert wrong is None or wrong.rms_m > 3 * right.rms_m


def test_the_plane_is_found_among_outliers() -> None:
    rng = np.random.default_rng(2)
    normal = np.array([0.0, -0.7, -0.714])
    normal /= np.linalg.norm(normal)
    e1 = np.cross(normal, [1.0, 0, 0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(normal, e1)
    on_plane = -0.6 * normal + rng.uniform(-0.3, 0.3, (400, 1)) * e1 + rng.uniform(-0.3, 0.3, (400, 1)) * e2
    outliers = rng.uniform(-0.5, 0.5, (200, 3)) + np.array([0.0, 0.0, 1.0])
    plane = fit_plane(np.vstack([on_plane + rng.normal(0, 0.001, on_plane.shape), outliers]), seed=0)
    assert plane is not None and plane.n_inliers >= 390
    assert abs(abs(plane.normal @ normal) - 1) < 1e-4
    assert abs(abs(plane.offset_m) - 0.6) < 0.002


def test_the_point_nearest_the_ray_is_on_the_line_and_the_gap_is_perpendicular_to_both() -> None:
    line_point, line_dir = np.array([0.2, -0.1, 1.0]), np.array([0.0, -0.8, 0.6])
    ray = np.array([0.25, 0.05, 1.0])
    p = closest_point_on_line_to_ray(line_point, line_dir, ray)
    assert np.linalg.norm(np.cross(p - line_point, line_dir)) < 1e-12
    s = (p @ ray) / (ray @ ray)
    gap = p - s * ray
    assert abs(gap @ line_dir) < 1e-12 and abs(gap @ ray) < 1e-12


def test_can_rotation_is_a_rotation_with_z_on_the_axis_and_turns_with_yaw() -> None:
    axis = np.array([0.1, -0.9, 0.4])
    axis /= np.linalg.norm(axis)
    r0, r90 = can_rotation(axis, 0.0), can_rotation(axis, np.pi / 2)
    for r in (r0, r90):
        assert np.allclose(r.T @ r, np.eye(3)) and np.isclose(np.linalg.det(r), 1.0)
        assert np.allclose(r[:, 2], axis)
    assert np.allclose(r90[:, 0], r0[:, 1])


def test_proposals_find_the_cluster_of_matches_and_its_scale() -> None:
    rng = np.random.default_rng(3)
    focal, can_height, distance = 580.0, 0.122, 1.0
    cluster = np.array([400.0, 300.0]) + rng.normal(0, 12, (15, 2))
    scattered = rng.uniform([0, 0], [640, 480], (15, 2))
    pixels = np.vstack([cluster, scattered])
    model_sizes = np.full(30, 0.004)  # features 4 mm across on the can
    query_sizes = model_sizes * focal / distance  # as they appear 1 m away
    windows = propose_windows(pixels, query_sizes, model_sizes, focal, can_height, (640, 480))
    (x, y, w, h), height_px = windows[0]
    assert x <= 400 <= x + w and y <= 300 <= y + h
    assert np.isclose(height_px, can_height * focal / distance, rtol=0.01)
    assert propose_windows(pixels[:2], query_sizes[:2], model_sizes[:2], focal, can_height, (640, 480)) == []
