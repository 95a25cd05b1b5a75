"""The head camera's noise model: a rendered RGB-D pair in, what an Asus Xtion would deliver out.

``apply_camera_noise(rgb, depth, camera_matrix, stamp_ns, config, motion)`` turns a noise-free
render (RGB uint8 (H, W, 3); metric z-depth float32 (H, W) [m], optical frame) into a noisy
pair. Sources and parameters: :mod:`services.camera.noise_config`. In order:

1. colour: motion blur over the exposure (:mod:`~services.camera.motion_blur`), then shot and
   read noise, rounded to 8 bits (:mod:`~services.camera.colour_noise`);
2. depth, on the true geometry: incidence angles from the depth image's normals, the
   projector's shadow, depth edges (:mod:`~services.camera.depth_dropout`);
3. depth sampling: every depth pixel looks at the scene shifted by the colour-depth
   misregistration plus lateral jitter (nearest pixel: no blends across edges);
4. depth measurement: disparity noise growing with Z² and the incidence angle, rounded to the
   sensor's disparity units (:mod:`~services.camera.depth_sensor`);
5. missing depth (0): shadow, random loss at edges, on dark and grazing surfaces, out of range.

The random stream of a frame is seeded by ``(config.seed, stamp_ns)``: the same frame gives the
same noise, whatever came before. ``config.enabled = False`` returns copies of the inputs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from services.camera.colour_noise import add_colour_noise
from services.camera.depth_dropout import (
    depth_edges,
    dropout_probability,
    luminance,
    out_of_range,
    projector_shadow,
)
from services.camera.depth_sensor import measure_depth, resample, sensor_sampling_maps
from services.camera.motion_blur import motion_blur
from services.camera.noise_config import CameraNoiseConfig
from services.camera.surface import incidence_angles


class CameraNoiseError(ValueError):
    """The images or calibration handed to the noise model are not what it expects."""


@dataclass(frozen=True)
class CameraMotion:
    """The camera's velocity during the exposure, both in the optical frame (z forward, x right,
    y down): ``linear_mps`` (3,) [m/s] and ``angular_radps`` (3,) [rad/s]."""

    linear_mps: np.ndarray = field(default_factory=lambda: np.zeros(3))
    angular_radps: np.ndarray = field(default_factory=lambda: np.zeros(3))


def frame_rng(seed: int, stamp_ns: int) -> np.random.Generator:
    """The random generator of the frame stamped ``stamp_ns`` [ns, sim time] under ``seed``."""
    if stamp_ns < 0 or seed < 0:
        raise CameraNoiseError(f"seed ({seed}) and stamp_ns ({stamp_ns}) must be non-negative integers")
    return np.random.default_rng(np.random.SeedSequence([int(seed), int(stamp_ns)]))


def check_rgbd(rgb: np.ndarray, depth: np.ndarray, camera_matrix: np.ndarray | None) -> None:
    """Raise :class:`CameraNoiseError` unless ``rgb`` is uint8 (H, W, 3), ``depth`` float32/64
    (H, W) of the same size, and ``camera_matrix`` a finite (3, 3) with positive focal lengths."""
    if not isinstance(rgb, np.ndarray) or rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
        got = f"{rgb.dtype} {rgb.shape}" if isinstance(rgb, np.ndarray) else type(rgb).__name__
        raise CameraNoiseError(f"rgb must be uint8 with shape (H, W, 3), got {got}")
    if not isinstance(depth, np.ndarray) or depth.dtype.kind != "f" or depth.shape != rgb.shape[:2]:
        got = f"{depth.dtype} {depth.shape}" if isinstance(depth, np.ndarray) else type(depth).__name__
        raise CameraNoiseError(f"depth must be float metres with shape {rgb.shape[:2]} (the rgb's), got {got}")
    if camera_matrix is None:
        raise CameraNoiseError("camera_matrix is missing: the noise model needs the (3, 3) intrinsics K")
    k = np.asarray(camera_matrix, dtype=float)
    if k.shape != (3, 3) or not np.all(np.isfinite(k)) or k[0, 0] <= 0 or k[1, 1] <= 0:
        raise CameraNoiseError(f"camera_matrix must be a finite (3, 3) K with fx, fy > 0, got {k.tolist()}")


def apply_camera_noise(
    rgb: np.ndarray,
    depth: np.ndarray,
    camera_matrix: np.ndarray,
    stamp_ns: int,
    config: CameraNoiseConfig | None = None,
    motion: CameraMotion | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The noisy ``(rgb, depth)`` of a rendered frame (new arrays; inputs untouched).

    ``rgb`` : (H, W, 3) uint8. ``depth`` : (H, W) float [m], z along the optical axis; 0 or NaN
    = no geometry. ``camera_matrix`` : (3, 3) ``K`` [px]. ``stamp_ns`` : the frame's sim-time
    stamp [ns] (seeds its noise). ``motion`` : the camera's velocity (blur); ``None`` = still.
    Returns rgb (H, W, 3) uint8 and depth (H, W) float32 [m] with 0 where there is no reading.
    """
    cfg = config or CameraNoiseConfig()
    check_rgbd(rgb, depth, camera_matrix)
    true_depth = np.where(np.isfinite(depth) & (depth > 0), depth, 0.0).astype(np.float32)
    if not cfg.enabled:
        return rgb.copy(), true_depth
    k = np.asarray(camera_matrix, dtype=float)
    rng = frame_rng(cfg.seed, stamp_ns)
    moving = motion or CameraMotion()
    blurred = motion_blur(
        rgb, true_depth, k, moving.linear_mps, moving.angular_radps, cfg.exposure_s, cfg.max_blur_samples
    )
    noisy_rgb = add_colour_noise(blurred, cfg.shot_noise_dn, cfg.read_noise_dn, rng)

    incidence = incidence_angles(true_depth, k)
    shadow = projector_shadow(true_depth, float(k[0, 0]), cfg.projector_baseline_m)
    edges = depth_edges(true_depth, cfg.edge_jump_m)
    incidence[edges] = 0.0  # no normal across a depth jump: the edge model decides these pixels
    maps = sensor_sampling_maps(true_depth.shape, cfg, rng)
    sampled_depth = resample(true_depth, maps)
    sampled_incidence = resample(incidence, maps, fill=float(np.pi / 2))
    sampled_luminance = resample(luminance(rgb), maps)
    sampled_shadow = resample(shadow.astype(np.uint8), maps) > 0
    sampled_edges = resample(edges.astype(np.uint8), maps) > 0

    measured = measure_depth(sampled_depth, sampled_incidence, cfg, rng)
    p_missing = dropout_probability(sampled_luminance, sampled_incidence, sampled_edges, cfg)
    missing = (rng.random(measured.shape, dtype=np.float32) < p_missing) | sampled_shadow
    missing |= out_of_range(sampled_depth, cfg)
    measured[missing] = 0.0
    return noisy_rgb, measured
