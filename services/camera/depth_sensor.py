"""The structured-light depth measurement: disparity noise, quantisation and sampling jitter.

A PrimeSense sensor (Kinect v1, Asus Xtion) measures the disparity ``d`` of its projected
pattern and reports ``Z = 1 / (k·d)`` with ``k = m/f`` (:class:`CameraNoiseConfig`'s
``disparity_per_inverse_depth``, 2.85e-3 /m per unit; Khoshelham & Elberink 2012). Gaussian
noise of ``σ_d`` units on ``d`` gives ``σ_Z ≈ k·Z²·σ_d``; rounding ``d`` to whole units gives the
sensor's depth steps ``k·Z²``. Nguyen, Izadi & Lovell (2012) add an incidence-angle term and a
lateral error of the depth pixel's position, both included here.
"""

from __future__ import annotations

import cv2
import numpy as np

from services.camera.noise_config import CameraNoiseConfig


def axial_noise_std_m(depth_m: np.ndarray, incidence_rad: np.ndarray, config: CameraNoiseConfig) -> np.ndarray:
    """σ of the depth error (H, W) [m] before quantisation, at z-depth ``depth_m`` (H, W) [m]
    and incidence angle ``incidence_rad`` (H, W) [rad, 0 = head-on]:
    ``k·Z²·σ_d + (σ_θ/√Z)·θ²/(π/2 − θ)²``."""
    depth = np.maximum(depth_m, 1e-6)
    theta = np.minimum(incidence_rad, np.deg2rad(config.grazing_end_deg))
    angle_term = config.incidence_noise_m / np.sqrt(depth) * theta**2 / np.maximum(np.pi / 2 - theta, 1e-3) ** 2
    return config.disparity_per_inverse_depth * depth**2 * config.disparity_noise_units + angle_term


def measured_std_m(depth_m: float, config: CameraNoiseConfig) -> float:
    """σ [m] of what the sensor reports for a head-on surface at ``depth_m`` [m]: the disparity
    noise plus, if quantising, the rounding's uniform error (variance 1/12 unit²)."""
    units_sq = config.disparity_noise_units**2 + (1.0 / 12.0 if config.quantise_depth else 0.0)
    return float(config.disparity_per_inverse_depth * depth_m**2 * np.sqrt(units_sq))


def measure_depth(
    depth_m: np.ndarray, incidence_rad: np.ndarray, config: CameraNoiseConfig, rng: np.random.Generator
) -> np.ndarray:
    """What the sensor reports (H, W) [m, float32] for the true z-depth ``depth_m`` (H, W) [m]
    (0 = no reading stays 0): disparity plus Gaussian noise, rounded to whole units if
    ``config.quantise_depth``, back to depth."""
    valid = depth_m > 0
    k = config.disparity_per_inverse_depth
    safe = np.where(valid, depth_m, 1.0)
    sigma_units = axial_noise_std_m(safe, incidence_rad, config) / (k * safe**2)
    disparity = 1.0 / (k * safe) + sigma_units * rng.standard_normal(depth_m.shape, dtype=np.float32)
    if config.quantise_depth:
        disparity = np.round(disparity)
    disparity = np.maximum(disparity, 1.0)
    return np.where(valid, 1.0 / (k * disparity), 0.0).astype(np.float32)


def sensor_sampling_maps(
    shape: tuple[int, int], config: CameraNoiseConfig, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """``cv2.remap`` maps (H, W) each [px, float32]: where each depth pixel samples the scene.

    The colour-depth misregistration shifts every sample by ``config.depth_shift_px``; the
    lateral noise jitters each by ``N(0, lateral_noise_px²)`` per axis (Nguyen et al. 2012).
    """
    height, width = shape
    dx, dy = config.depth_shift_px
    map_u = np.broadcast_to(np.arange(width, dtype=np.float32)[None, :] - np.float32(dx), shape).copy()
    map_v = np.broadcast_to(np.arange(height, dtype=np.float32)[:, None] - np.float32(dy), shape).copy()
    if config.lateral_noise_px > 0:
        map_u += np.float32(config.lateral_noise_px) * rng.standard_normal(shape, dtype=np.float32)
        map_v += np.float32(config.lateral_noise_px) * rng.standard_normal(shape, dtype=np.float32)
    return map_u, map_v


def resample(image: np.ndarray, maps: tuple[np.ndarray, np.ndarray], fill: float = 0.0) -> np.ndarray:
    """``image`` (H, W) sampled at ``maps`` with the nearest pixel (a depth pixel takes one
    surface's value, never a blend of two); outside the image: ``fill``."""
    return cv2.remap(
        image, maps[0], maps[1], interpolation=cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT, borderValue=fill
    )
