"""Snapping millimetre depth back onto the structured-light sensor's lattice before the marker's
plane fit: the sensor's readings come back exactly where the lattice is coarser than the
rounding, other values are kept, and the fitted plane of a marker whose depth went through the
wire tilts less than without the snapping."""

from __future__ import annotations

import numpy as np

from services.camera.noise_config import CameraNoiseConfig
from services.image_codec import depth_to_mm
from services.vision.depth_refine import fit_plane, snap_to_disparity_lattice
from services.vision.markers import XTION_DISPARITY_PER_INVERSE_M, MarkerConfig

K = XTION_DISPARITY_PER_INVERSE_M


def test_the_default_is_the_camera_models_sensor() -> None:
    assert MarkerConfig().depth_lattice_per_inverse_m == CameraNoiseConfig().disparity_per_inverse_depth


def test_lattice_readings_come_back_exactly_from_millimetres() -> None:
    disparity = np.arange(round(1 / (K * 3.0)), round(1 / (K * 0.66)))  # 0.66-3 m
    lattice = 1.0 / (K * disparity)
    millimetres = depth_to_mm(lattice[None, :].astype(np.float32))[0] * 1e-3
    assert np.abs(millimetres - lattice).max() > 4e-4  # the rounding is there
    np.testing.assert_allclose(snap_to_disparity_lattice(millimetres, K), lattice, rtol=0, atol=1e-9)


def test_values_the_lattice_cannot_explain_are_kept() -> None:
    near = np.array([0.52, 0.55, 0.60])  # the lattice is finer than a millimetre step there
    np.testing.assert_array_equal(snap_to_disparity_lattice(near, K), near)
    disparity = round(1 / (K * 1.5))
    off = np.array([1.0 / (K * (disparity + 0.5))])  # halfway between two lattice values (±2 mm)
    np.testing.assert_array_equal(snap_to_disparity_lattice(off, K), off)


def test_snapping_removes_the_tilt_the_rounding_puts_into_a_small_plane() -> None:
    """A 6 cm patch at 1.1 m seen almost head-on spans only a few lattice steps: the rounding
    of each step to the millimetre tilts the plane fitted to them; snapped, the tilt is the
    sensor's own (its noise dithered, as the camera model draws it)."""
    rng = np.random.default_rng(4)
    worst_rounded = worst_snapped = 0.0
    for trial in range(40):
        normal = np.array([rng.normal(0, 0.08), rng.normal(0, 0.08), -1.0])
        normal /= np.linalg.norm(normal)
        xy = rng.uniform(-0.03, 0.03, (800, 2))
        centre = 1.0 + 0.005 * trial
        # the plane n·X = n·c through (0, 0, centre): z for each (x, y) on it
        z = centre - (normal[0] * xy[:, 0] + normal[1] * xy[:, 1]) / normal[2]
        disparity = np.rint(1.0 / (K * z) + rng.normal(0, 0.5, len(z)))
        sensor = 1.0 / (K * disparity)
        rounded = np.rint(sensor * 1000.0) / 1000.0
        errors = []
        for depth in (sensor, rounded, snap_to_disparity_lattice(rounded, K)):
            points = np.column_stack([xy * (depth / z)[:, None], depth])
            fitted = fit_plane(points).normal
            errors.append(np.degrees(np.arccos(min(abs(float(fitted @ normal)), 1.0))))
        np.testing.assert_allclose(errors[2], errors[0], atol=1e-6)  # snapped: the sensor's own fit
        worst_rounded = max(worst_rounded, errors[1] - errors[0])
        worst_snapped = max(worst_snapped, errors[2] - errors[0])
    assert worst_rounded > 0.05  # the millimetre rounding does tilt some of these planes
    assert worst_snapped < 1e-6
