"""The head camera's noise model: a rendered RGB-D pair in, what an Asus Xtion would deliver out.

``apply_camera_noise(rgb, depth, camera_matrix, stamp_ns, config, motion)`` turns a noise-free
render (RGB uint8 (H, W, 3); metric z-depth float32 (H, W) [m], optical frame) into a noisy
pair. Sources and parameters: :mod:`services.camera.noise_config`. In order:

1. colour: motion blur over the exposure (:mod:`~services.camera.motion_blur`), then shot and
   read noise, rounded to 8 bits (:mod:`~services.camera.colour_noise`);
2. depth, per scene point on the true geometry: incidence angles from the depth image's
   normals, the projector's shadow, depth edges (:mod:`~services.camera.depth_dropout`), and
   from them the chance of no reading (dark, grazing, edge; certain in the shadow and out of
   range) and the disparity with its noise σ (:mod:`~services.camera.depth_sensor`);
3. depth sampling: every depth pixel takes those values from the scene point shifted by the
   colour-depth misregistration plus lateral jitter (nearest pixel: no blends across edges);
4. depth measurement: the sampled disparity plus Gaussian noise, rounded to the sensor's
   disparity units, back to depth;
5. missing depth (0) where a uniform draw falls below the sampled chance of no reading.

The random stream of a frame is seeded by ``(config.seed, stamp_ns)``: the same frame gives the
same noise (the same bytes), whatever came before. Its draws, in order: colour normals
(H, W, 3), lateral jitter normals (2, H, W) if ``lateral_noise_px > 0``, disparity normals
(H, W), dropout uniforms (H, W); normals by :func:`standard_normal_float32`.
``config.enabled = False`` returns copies of the inputs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from services.camera.colour_noise import add_colour_noise
from services.camera.depth_dropout import (
    depth_edges,
    dropout_probability,
    luminance,
    out_of_range,
    projector_shadow,
)
from services.camera.depth_sensor import depth_from_disparity, disparity_statistics, resample, sensor_sampling_map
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


def standard_normal_float32(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """Standard normal draws of ``shape``, float32, by the Box-Muller transform of ``rng``'s
    float32 uniforms (2-3x faster here than ``rng.standard_normal(dtype=np.float32)``, whose
    ziggurat draws one value per call of its inner loop).

    Pairs ``(u1, u2)`` of uniforms on (0, 1] × [0, 1) give ``√(−2 ln u1)·cos(2π u2)`` and
    ``√(−2 ln u1)·sin(2π u2)``, two independent standard normals. The uniforms' 24-bit
    resolution bounds the radius, so the largest draw is 5.77 (a normal exceeds it with
    probability 8e-9). Deterministic for a given generator state.
    """
    count = math.prod(shape)
    half = (count + 1) // 2
    uniform = rng.random(2 * half, dtype=np.float32)
    radius, angle = uniform[:half], uniform[half:]
    np.subtract(np.float32(1.0), radius, out=radius)  # (0, 1]: log stays finite
    np.log(radius, out=radius)
    radius *= np.float32(-2.0)
    np.sqrt(radius, out=radius)
    angle *= np.float32(2.0 * np.pi)
    draws = np.empty(2 * half, np.float32)
    np.cos(angle, out=draws[:half])
    np.sin(angle, out=draws[half:])
    draws[:half] *= radius
    draws[half:] *= radius
    return draws[:count].reshape(shape)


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
    # the frame's random draws, always in this order: colour, lateral jitter, disparity, dropout
    blurred = motion_blur(
        rgb, true_depth, k, moving.linear_mps, moving.angular_radps, cfg.exposure_s, cfg.max_blur_samples
    )
    noisy_rgb = add_colour_noise(blurred, cfg.shot_noise_dn, cfg.read_noise_dn, standard_normal_float32(rng, rgb.shape))

    # everything a depth pixel's reading depends on, per scene point (before the sampling)
    incidence = incidence_angles(true_depth, k)
    edges = depth_edges(true_depth, cfg.edge_jump_m)
    # (masks applied by arithmetic, which is exact here and faster than boolean indexing)
    incidence *= ~edges  # no normal across a depth jump (θ = 0): the edge model decides these pixels
    p_missing = dropout_probability(luminance(rgb), incidence, edges, cfg)
    np.maximum(p_missing, projector_shadow(true_depth, float(k[0, 0]), cfg.projector_baseline_m), out=p_missing)
    np.maximum(p_missing, out_of_range(true_depth, cfg), out=p_missing)  # includes the pixels without depth (0)
    disparity_units, std_units = disparity_statistics(true_depth, incidence, cfg)
    scene = cv2.merge([disparity_units, std_units, p_missing])

    # each depth pixel reads one scene point (shifted, jittered; outside the image: nothing)
    jitter = standard_normal_float32(rng, (2, *true_depth.shape)) if cfg.lateral_noise_px > 0 else None
    sampled = resample(scene, sensor_sampling_map(true_depth.shape, cfg, jitter), fill=(1.0, 0.0, 1.0))
    measured = depth_from_disparity(
        sampled[..., 0], sampled[..., 1], standard_normal_float32(rng, true_depth.shape), cfg
    )
    measured *= rng.random(measured.shape, dtype=np.float32) >= sampled[..., 2]  # missing: 0
    return noisy_rgb, measured
