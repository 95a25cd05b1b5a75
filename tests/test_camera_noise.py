"""The camera noise model: its statistics against the sensor model it cites, its dropouts, its
switch and its seeding."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from pydantic import ValidationError

from services.camera.colour_noise import add_colour_noise, colour_noise_std_dn
from services.camera.depth_dropout import projector_shadow
from services.camera.depth_sensor import (
    axial_noise_std_m,
    disparity_statistics,
    measured_std_m,
    resample,
    sensor_sampling_map,
)
from services.camera.motion_blur import image_motion_px_per_s, motion_blur
from services.camera.noise import CameraMotion, CameraNoiseError, apply_camera_noise, standard_normal_float32
from services.camera.noise_config import CameraNoiseConfig
from services.camera.surface import incidence_angles, pixel_grid, ray_norm_sq, surface_normals

H, W = 240, 320
K = np.array([[290.0, 0.0, 159.5], [0.0, 290.0, 119.5], [0.0, 0.0, 1.0]])
GREY = np.full((H, W, 3), 128, np.uint8)
QUIET: dict[str, Any] = {"edge_dropout_probability": 0.0, "dark_dropout_probability": 0.0, "lateral_noise_px": 0.0}


def flat(depth_m: float) -> np.ndarray:
    return np.full((H, W), depth_m, np.float32)


def step_scene(near_m: float = 1.0, far_m: float = 2.0, columns: tuple[int, int] = (140, 200)) -> np.ndarray:
    """A far background with a near vertical slab over ``columns``."""
    depth = flat(far_m)
    depth[:, columns[0] : columns[1]] = near_m
    return depth


def test_off_returns_the_render_unchanged() -> None:
    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 256, (H, W, 3), dtype=np.uint8)
    depth = (1.0 + rng.random((H, W))).astype(np.float32)
    depth[5, 7] = np.nan
    out_rgb, out_depth = apply_camera_noise(rgb, depth, K, 0, CameraNoiseConfig(enabled=False))
    assert np.array_equal(out_rgb, rgb) and out_rgb is not rgb
    assert out_depth[5, 7] == 0.0  # NaN (no geometry) is reported as 0, the driver's "no reading"
    valid = np.isfinite(depth)
    assert np.array_equal(out_depth[valid], depth[valid])


def test_same_seed_and_stamp_same_frame_other_stamp_other_noise() -> None:
    depth, cfg = step_scene(), CameraNoiseConfig(seed=3)
    a = apply_camera_noise(GREY, depth, K, 1_000, cfg)
    b = apply_camera_noise(GREY, depth, K, 1_000, cfg)
    c = apply_camera_noise(GREY, depth, K, 2_000, cfg)
    d = apply_camera_noise(GREY, depth, K, 1_000, CameraNoiseConfig(seed=4))
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert not np.array_equal(a[1], c[1]) and not np.array_equal(a[0], c[0])
    assert not np.array_equal(a[1], d[1])


@pytest.mark.parametrize("distance_m", [1.0, 2.0])
def test_depth_noise_grows_as_the_square_of_distance(distance_m: float) -> None:
    """σ_Z = (m/f)·Z²·σ_d (Khoshelham & Elberink 2012) plus the rounding to disparity units."""
    cfg = CameraNoiseConfig(**QUIET)
    errors = []
    for stamp in range(4):
        _, depth = apply_camera_noise(GREY, flat(distance_m), K, stamp, cfg)
        errors.append(depth[20:-20, 20:-20] - distance_m)
    error = np.concatenate([e.ravel() for e in errors])
    expected = measured_std_m(distance_m, cfg)
    assert expected == pytest.approx(2.85e-3 * distance_m**2 * np.sqrt(0.25 + 1 / 12))
    assert np.std(error) == pytest.approx(expected, rel=0.08)
    assert abs(np.mean(error)) < 0.1 * expected


def test_depth_is_quantised_in_disparity_units() -> None:
    cfg = CameraNoiseConfig(**QUIET, disparity_noise_units=0.0)
    true = np.linspace(0.9, 1.1, W, dtype=np.float32)[None, :].repeat(H, axis=0)
    _, depth = apply_camera_noise(GREY, true, K, 0, cfg)
    units = 1.0 / (cfg.disparity_per_inverse_depth * depth[depth > 0])
    assert np.allclose(units, np.round(units), atol=1e-3)
    steps = np.diff(np.unique(depth[depth > 0]))
    # at 1 m one disparity unit is (m/f)·Z² ≈ 2.85 mm of depth
    assert np.median(steps) == pytest.approx(2.85e-3, rel=0.15)


def test_projector_shadow_has_the_triangulation_width() -> None:
    depth = step_scene(1.0, 2.0, (140, 200))
    shadow = projector_shadow(depth, focal_px=290.0, baseline_m=0.075)
    width = 290.0 * 0.075 * (1 / 1.0 - 1 / 2.0)  # f·b·(1/Z_near − 1/Z_far) ≈ 10.9 px
    row = shadow[100]
    assert not row[140:].any()  # the slab and the background to its right are lit
    shadowed = np.flatnonzero(row)
    assert shadowed.max() == 139
    assert len(shadowed) == pytest.approx(width, abs=1.0)


def test_missing_depth_at_edges_and_dark_surfaces_only_there() -> None:
    cfg = CameraNoiseConfig(lateral_noise_px=0.0, depth_shift_px=(0.0, 0.0), projector_baseline_m=0.0)
    rgb = GREY.copy()
    rgb[:, :60] = 0  # a black (infrared-absorbing) strip
    depth = step_scene(1.0, 2.0, (140, 200))
    missing = np.mean([apply_camera_noise(rgb, depth, K, s, cfg)[1] == 0 for s in range(6)], axis=0)
    edge_columns = [139, 140, 199, 200]
    assert missing[5:-5, edge_columns].mean() == pytest.approx(cfg.edge_dropout_probability, abs=0.05)
    assert missing[5:-5, 5:55].mean() == pytest.approx(cfg.dark_dropout_probability, abs=0.05)
    plain = missing[5:-5, 70:130]
    assert plain.mean() < 0.005


def test_grazing_surfaces_lose_their_depth() -> None:
    """A floor-like plane seen at ~80° from its normal has almost no reading; head-on, all."""
    cfg = CameraNoiseConfig(**QUIET)
    tilt = np.deg2rad(80.0)
    # plane through (0, 0, 1.5) with normal tilted 80° from the optical axis, about the x axis
    normal = np.array([0.0, -np.sin(tilt), -np.cos(tilt)])
    v = (np.arange(H) - K[1, 2]) / K[1, 1]
    u = (np.arange(W) - K[0, 2]) / K[0, 0]
    rays = np.stack(np.broadcast_arrays(u[None, :], v[:, None], np.ones((H, W))), axis=-1)
    depth = ((normal @ [0.0, 0.0, 1.5]) / (rays @ normal)).astype(np.float32)
    depth[(depth < 0) | (depth > 4.0)] = 0.0
    angles = incidence_angles(depth, K)
    centre = np.rad2deg(angles[H // 2, W // 2])
    assert centre == pytest.approx(80.0, abs=0.5)
    _, noisy = apply_camera_noise(GREY, depth, K, 0, cfg)
    near_centre = (slice(H // 2 - 10, H // 2 + 10), slice(W // 2 - 10, W // 2 + 10))
    assert np.mean(noisy[near_centre] == 0) > 0.5
    _, head_on = apply_camera_noise(GREY, flat(1.5), K, 0, cfg)
    assert np.mean(head_on[near_centre] == 0) == 0.0


def test_normals_of_a_plane_face_the_camera() -> None:
    normals = surface_normals(flat(1.2), K)
    assert np.allclose(normals[1:-1, 1:-1], [0.0, 0.0, -1.0], atol=1e-5)
    assert np.allclose(normals[0], normals[1]) and np.allclose(normals[:, -1], normals[:, -2])
    holed = flat(1.2)
    holed[50, 50] = 0.0
    assert np.all(surface_normals(holed, K)[[49, 50, 51], 50] == 0)


def test_misregistration_shifts_depth_against_colour() -> None:
    cfg = CameraNoiseConfig(
        **QUIET, depth_shift_px=(3.0, 0.0), projector_baseline_m=0.0, disparity_noise_units=0.0, quantise_depth=False
    )
    _, depth = apply_camera_noise(GREY, step_scene(1.0, 2.0, (140, 200)), K, 0, cfg)
    aligned = cfg.model_copy(update={"depth_shift_px": (0.0, 0.0)})
    _, reference = apply_camera_noise(GREY, step_scene(1.0, 2.0, (140, 200)), K, 0, aligned)
    near = np.flatnonzero(np.abs(depth[100] - 1.0) < 0.01)
    assert np.array_equal(near, np.flatnonzero(np.abs(reference[100] - 1.0) < 0.01) + 3)
    assert near.min() == 143 and near.max() == 202


def test_out_of_range_reads_zero() -> None:
    cfg = CameraNoiseConfig(**QUIET)
    _, too_near = apply_camera_noise(GREY, flat(0.3), K, 0, cfg)
    _, too_far = apply_camera_noise(GREY, flat(6.0), K, 0, cfg)
    assert np.all(too_near == 0) and np.all(too_far == 0)


def test_colour_noise_std_is_shot_plus_read() -> None:
    cfg = CameraNoiseConfig()
    noisy = np.stack([apply_camera_noise(GREY, flat(1.0), K, s, cfg)[0] for s in range(3)]).astype(float)
    expected = float(colour_noise_std_dn(np.array(128.0), cfg.shot_noise_dn, cfg.read_noise_dn))
    assert expected == pytest.approx(np.sqrt(0.12 * 128 + 1.5**2))
    assert np.std(noisy - 128) == pytest.approx(expected, rel=0.05)
    dark = np.zeros_like(GREY) + 10
    dark_noisy = apply_camera_noise(dark, flat(1.0), K, 0, cfg)[0].astype(float)
    assert np.std(dark_noisy - 10) < 0.7 * expected  # brighter pixels are noisier


def test_motion_blur_streaks_along_the_image_motion() -> None:
    """Turning about the camera's y axis (down) moves the image sideways by f·ω per second:
    a thin vertical line spreads over f·ω·T pixels of the row and not at all along the column."""
    image = np.zeros((H, W, 3), np.uint8)
    image[:, 160] = 255
    omega, exposure = 0.5, 0.02
    u_dot, v_dot = image_motion_px_per_s(flat(1.0), K, np.zeros(3), np.array([0.0, omega, 0.0]))
    assert u_dot[H // 2, W // 2] == pytest.approx(-K[0, 0] * omega, rel=1e-3)
    assert abs(v_dot[H // 2, W // 2]) < 1e-3 * abs(u_dot[H // 2, W // 2])
    blurred = motion_blur(image, flat(1.0), K, np.zeros(3), np.array([0.0, omega, 0.0]), exposure)
    row = blurred[H // 2, :, 0]
    lit = np.flatnonzero(row > 1.0)
    streak = K[0, 0] * omega * exposure  # 2.9 px
    assert lit.max() - lit.min() == pytest.approx(streak, abs=1.5)
    assert row.sum() == pytest.approx(255.0, rel=0.02)  # blur moves light, it does not add any
    still = motion_blur(image, flat(1.0), K, np.zeros(3), np.zeros(3), exposure)
    assert np.array_equal(still, image.astype(np.float32))


def test_translation_blurs_near_things_more() -> None:
    u_dot, _ = image_motion_px_per_s(step_scene(1.0, 2.0), K, np.array([0.2, 0.0, 0.0]), np.zeros(3))
    assert u_dot[100, 170] == pytest.approx(2 * u_dot[100, 20], rel=1e-3)


def test_blur_is_applied_with_motion() -> None:
    image = np.zeros((H, W, 3), np.uint8)
    image[:, ::8] = 255
    cfg = CameraNoiseConfig(shot_noise_dn=0.0, read_noise_dn=0.0)
    still, _ = apply_camera_noise(image, flat(1.0), K, 0, cfg)
    moving, _ = apply_camera_noise(image, flat(1.0), K, 0, cfg, CameraMotion(angular_radps=np.array([0.0, 1.0, 0.0])))
    assert np.array_equal(still, image)
    assert moving.astype(float).std() < 0.5 * image.astype(float).std()


def test_bad_images_and_calibration_are_named() -> None:
    with pytest.raises(CameraNoiseError, match=r"rgb must be uint8 with shape \(H, W, 3\), got float32"):
        apply_camera_noise(GREY.astype(np.float32), flat(1.0), K, 0)
    with pytest.raises(CameraNoiseError, match=r"depth must be float metres with shape \(240, 320\)"):
        apply_camera_noise(GREY, np.ones((10, 10), np.float32), K, 0)
    with pytest.raises(CameraNoiseError, match="camera_matrix is missing"):
        apply_camera_noise(GREY, flat(1.0), None, 0)  # type: ignore[arg-type]
    with pytest.raises(CameraNoiseError, match="must be non-negative"):
        apply_camera_noise(GREY, flat(1.0), K, -1)


def test_config_rejects_inverted_ranges() -> None:
    with pytest.raises(ValidationError, match=r"min_range_m \(5.0\) must be below max_range_m \(4.5\)"):
        CameraNoiseConfig(min_range_m=5.0)
    with pytest.raises(ValidationError, match="grazing_start_deg"):
        CameraNoiseConfig(grazing_start_deg=86.0, grazing_end_deg=85.0)
    with pytest.raises(ValidationError, match="extra"):
        CameraNoiseConfig(sigma=1.0)  # type: ignore[call-arg]


# --- the fast implementation: its random source, its caches, and what it must not change ------


def test_box_muller_draws_are_independent_standard_normals() -> None:
    from scipy.special import ndtr

    draws = standard_normal_float32(np.random.default_rng(11), (3, 50_001))  # odd count: one pair half used
    assert draws.shape == (3, 50_001) and draws.dtype == np.float32
    flat_draws = draws.ravel().astype(np.float64)
    assert abs(flat_draws.mean()) < 0.01 and flat_draws.var() == pytest.approx(1.0, abs=0.015)
    ordered = np.sort(flat_draws)  # Kolmogorov-Smirnov against Φ, at the 1 % level (1.63/√n)
    ks = np.max(np.abs(np.arange(1, ordered.size + 1) / ordered.size - ndtr(ordered)))
    assert ks < 1.63 / np.sqrt(ordered.size)
    excess_kurtosis = np.mean(flat_draws**4) / np.mean(flat_draws**2) ** 2 - 3.0
    assert abs(excess_kurtosis) < 0.05  # Gaussian tails, not a uniform's (−1.2) or a Laplace's (3)
    pairs = (flat_draws.size + 1) // 2  # draw i is cos of pair i, draw pairs + i the sin of the same pair
    cosines, sines = flat_draws[: flat_draws.size - pairs], flat_draws[pairs:]
    four_sigma = 4.0 / np.sqrt(cosines.size)  # of a correlation between independent variables
    assert abs(np.corrcoef(cosines, sines)[0, 1]) < four_sigma
    assert abs(np.corrcoef(cosines**2, sines**2)[0, 1]) < four_sigma  # independent, not only uncorrelated
    assert np.abs(flat_draws).max() <= np.sqrt(-2 * np.log(2.0**-24)) + 1e-4  # the 24-bit radius bound


def test_same_seed_and_stamp_same_bytes_while_moving_and_whatever_the_threads() -> None:
    """Lockstep replays rely on it: the blurred, noisy frame is a function of (seed, stamp)."""
    import cv2

    rng = np.random.default_rng(5)
    rgb = rng.integers(0, 256, (H, W, 3), dtype=np.uint8)
    depth = step_scene()
    motion = CameraMotion(linear_mps=np.array([0.05, 0.0, 0.1]), angular_radps=np.array([0.0, 0.3, 0.1]))
    threads = cv2.getNumThreads()
    try:
        cv2.setNumThreads(1)
        one = apply_camera_noise(rgb, depth, K, 42, CameraNoiseConfig(seed=2), motion)
        cv2.setNumThreads(max(2, threads))
        many = apply_camera_noise(rgb, depth, K, 42, CameraNoiseConfig(seed=2), motion)
    finally:
        cv2.setNumThreads(threads)
    assert one[0].tobytes() == many[0].tobytes() and one[1].tobytes() == many[1].tobytes()


def test_inputs_are_left_untouched() -> None:
    """The model works in place on its own arrays only (the still path hands the render on)."""
    rng = np.random.default_rng(6)
    rgb = rng.integers(0, 256, (H, W, 3), dtype=np.uint8)
    depth = step_scene()
    rgb_before, depth_before = rgb.copy(), depth.copy()
    for motion in (None, CameraMotion(angular_radps=np.array([0.0, 0.3, 0.0]))):
        out_rgb, out_depth = apply_camera_noise(rgb, depth, K, 1, CameraNoiseConfig(), motion)
        assert out_rgb is not rgb and out_depth is not depth
    assert np.array_equal(rgb, rgb_before) and np.array_equal(depth, depth_before)


def test_views_of_odd_sizes_give_what_their_copies_give() -> None:
    """Renders arrive as views (rows flipped, channels sliced); OpenCV must see the same pixels."""
    rng = np.random.default_rng(7)
    rgb = rng.integers(0, 256, (121, 162, 4), dtype=np.uint8)[::-1, 1:, :3]  # (121, 161, 3), negative strides
    depth = np.ascontiguousarray((1.0 + rng.random((161, 121))).T)[::-1]  # float64, flipped
    motion = CameraMotion(linear_mps=np.array([0.1, 0.0, 0.2]), angular_radps=np.array([0.2, 0.3, 0.1]))
    viewed = apply_camera_noise(rgb, depth, K, 9, CameraNoiseConfig(), motion)
    copied = apply_camera_noise(rgb.copy(), depth.copy(), K, 9, CameraNoiseConfig(), motion)
    assert viewed[0].shape == (121, 161, 3) and viewed[1].dtype == np.float32
    assert np.array_equal(viewed[0], copied[0]) and np.array_equal(viewed[1], copied[1])


def test_cached_grids_are_read_only() -> None:
    columns, rows = pixel_grid(H, W)
    assert columns[3, 7] == 7 and rows[3, 7] == 3
    with pytest.raises(ValueError, match="read-only"):
        columns[0, 0] = 1.0
    norm_sq = ray_norm_sq(K, H, W)
    assert norm_sq[int(K[1, 2]) + 1, int(K[0, 2]) + 1] == pytest.approx(1.0 + 2 * (0.5 / 290.0) ** 2)
    with pytest.raises(ValueError, match="read-only"):
        norm_sq[0, 0] = 1.0


def test_int16_sampling_map_reads_what_a_float_map_reads() -> None:
    """``sensor_sampling_map``'s int16 map takes the same pixel as cv2.remap's nearest rounding
    of the float positions ``(u − dx + σ·n_u, v − dy + σ·n_v)`` it replaces."""
    import cv2

    cfg = CameraNoiseConfig(lateral_noise_px=1.3, depth_shift_px=(0.7, -0.4))
    normals = standard_normal_float32(np.random.default_rng(8), (2, H, W))
    map_u = np.arange(W, dtype=np.float32)[None, :] - np.float32(0.7) + np.float32(1.3) * normals[0]
    map_v = np.arange(H, dtype=np.float32)[:, None] + np.float32(0.4) + np.float32(1.3) * normals[1]
    image = np.random.default_rng(9).random((H, W), dtype=np.float32)
    expected = cv2.remap(image, map_u, map_v, cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT, borderValue=-1.0)
    sampled = resample(image, sensor_sampling_map((H, W), cfg, normals.copy()), fill=-1.0)
    assert np.array_equal(sampled, expected)
    assert np.mean(sampled == -1.0) > 0  # some samples fall outside the image and read the fill


def test_lateral_jitter_offsets_follow_the_rounded_gaussian() -> None:
    """The column a depth pixel reads is ``u + round(−dx + σ·n)``: its histogram is the
    Gaussian's mass on each unit interval (Nguyen et al.'s lateral noise, nearest pixel)."""
    from scipy.special import ndtr

    sigma, dx = 0.8, 0.7
    cfg = CameraNoiseConfig(lateral_noise_px=sigma, depth_shift_px=(dx, 0.0))
    sampling = sensor_sampling_map((H, W), cfg, standard_normal_float32(np.random.default_rng(10), (2, H, W)))
    offsets = sampling[20:-20, 20:-20, 0].astype(int) - np.arange(20, W - 20)[None, :]
    values = np.arange(-5, 5)
    observed = np.array([np.mean(offsets == j) for j in values])
    expected = ndtr((values + 0.5 + dx) / sigma) - ndtr((values - 0.5 + dx) / sigma)
    assert np.allclose(observed, expected, atol=0.004)


def test_disparity_statistics_are_the_axial_noise_in_disparity_units() -> None:
    cfg = CameraNoiseConfig()
    depth = np.linspace(0.6, 4.0, W, dtype=np.float32)[None, :].repeat(H, axis=0)
    incidence = np.linspace(0.0, np.deg2rad(84.0), H, dtype=np.float32)[:, None].repeat(W, axis=1)
    mean_units, std_units = disparity_statistics(depth, incidence, cfg)
    k = cfg.disparity_per_inverse_depth
    assert np.allclose(mean_units, 1.0 / (k * depth.astype(float)), rtol=1e-5)
    expected = axial_noise_std_m(depth.astype(float), incidence.astype(float), cfg) / (k * depth.astype(float) ** 2)
    assert np.allclose(std_units, expected, rtol=1e-4)
    assert std_units[0, 0] == pytest.approx(cfg.disparity_noise_units, rel=1e-6)  # head-on: σ_d alone


def test_colour_noise_on_a_blurred_image_keeps_its_std() -> None:
    """Blur moves light without changing a uniform image, so the noise is the shot + read model."""
    cfg = CameraNoiseConfig()
    turning = CameraMotion(angular_radps=np.array([0.0, 0.3, 0.0]))
    noisy = np.stack([apply_camera_noise(GREY, flat(1.0), K, s, cfg, turning)[0] for s in range(3)]).astype(float)
    expected = float(colour_noise_std_dn(np.array(128.0), cfg.shot_noise_dn, cfg.read_noise_dn))
    assert abs(np.mean(noisy - 128)) < 0.05 and np.std(noisy - 128) == pytest.approx(expected, rel=0.05)


def test_noise_draws_of_the_wrong_shape_are_named() -> None:
    with pytest.raises(ValueError, match=r"standard_normal must be float32 with the rgb's shape \(240, 320, 3\)"):
        add_colour_noise(GREY, 0.12, 1.5, np.zeros((H, W), np.float32))
    with pytest.raises(ValueError, match=r"standard_normal_uv must be \(2, 240, 320\) draws, got None"):
        sensor_sampling_map((H, W), CameraNoiseConfig(), None)
