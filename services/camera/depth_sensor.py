"""The structured-light depth measurement: disparity noise, quantisation and sampling jitter.

A PrimeSense sensor (Kinect v1, Asus Xtion) measures the disparity ``d`` of its projected
pattern and reports ``Z = 1 / (k·d)`` with ``k = m/f`` (:class:`CameraNoiseConfig`'s
``disparity_per_inverse_depth``, 2.85e-3 /m per unit; Khoshelham & Elberink 2012). Gaussian
noise of ``σ_d`` units on ``d`` gives ``σ_Z ≈ k·Z²·σ_d``; rounding ``d`` to whole units gives the
sensor's depth steps ``k·Z²``. Nguyen, Izadi & Lovell (2012) add an incidence-angle term and a
lateral error of the depth pixel's position, both included here.
"""

from __future__ import annotations

import functools

import cv2
import numpy as np

from services.camera.noise_config import CameraNoiseConfig


def axial_noise_std_m(depth_m: np.ndarray, incidence_rad: np.ndarray, config: CameraNoiseConfig) -> np.ndarray:
    """σ of the depth error (H, W) [m] before quantisation, at z-depth ``depth_m`` (H, W) [m]
    and incidence angle ``incidence_rad`` (H, W) [rad, 0 = head-on]:
    ``k·Z²·σ_d + (σ_θ/√Z)·θ²/(π/2 − θ)²``."""
    depth = np.maximum(depth_m, 1e-6)
    k = config.disparity_per_inverse_depth
    return k * depth**2 * config.disparity_noise_units + _angle_term_m(depth, incidence_rad, config)


def _angle_term_m(depth_m: np.ndarray, incidence_rad: np.ndarray, config: CameraNoiseConfig) -> np.ndarray:
    """Nguyen et al.'s incidence term ``(σ_θ/√Z)·θ²/(π/2 − θ)²`` (H, W) [m], float32 for float32
    inputs (``depth_m`` > 0)."""
    theta = np.minimum(incidence_rad, float(np.deg2rad(config.grazing_end_deg)))
    to_grazing = np.subtract(float(np.pi / 2), theta)
    np.maximum(to_grazing, 1e-3, out=to_grazing)
    np.divide(theta, to_grazing, out=theta)
    np.multiply(theta, theta, out=theta)
    theta *= config.incidence_noise_m
    theta /= np.sqrt(depth_m)
    return theta


def measured_std_m(depth_m: float, config: CameraNoiseConfig) -> float:
    """σ [m] of what the sensor reports for a head-on surface at ``depth_m`` [m]: the disparity
    noise plus, if quantising, the rounding's uniform error (variance 1/12 unit²)."""
    units_sq = config.disparity_noise_units**2 + (1.0 / 12.0 if config.quantise_depth else 0.0)
    return float(config.disparity_per_inverse_depth * depth_m**2 * np.sqrt(units_sq))


def disparity_statistics(
    depth_m: np.ndarray, incidence_rad: np.ndarray, config: CameraNoiseConfig
) -> tuple[np.ndarray, np.ndarray]:
    """The true disparity ``1/(k·Z)`` and the σ of its measurement, each (H, W) float32
    [disparity units], of a surface at z-depth ``depth_m`` (H, W) [m] seen at ``incidence_rad``
    (H, W) [rad]: σ = :func:`axial_noise_std_m` / (k·Z²). Pixels without depth (0) are given
    Z = 1 m (finite values; their reading is dropped anyway)."""
    k = config.disparity_per_inverse_depth
    safe = np.where(depth_m > 0, depth_m, np.float32(1.0)).astype(np.float32, copy=False)
    inverse_depth = np.reciprocal(safe)
    std_units = _angle_term_m(safe, incidence_rad.astype(np.float32, copy=False), config)
    std_units *= inverse_depth
    std_units *= inverse_depth
    std_units *= 1.0 / k
    std_units += config.disparity_noise_units
    inverse_depth *= 1.0 / k
    return inverse_depth, std_units


def depth_from_disparity(
    disparity_units: np.ndarray, std_units: np.ndarray, standard_normal: np.ndarray, config: CameraNoiseConfig
) -> np.ndarray:
    """What the sensor reports (H, W) float32 [m] for the true disparities ``disparity_units``
    (H, W) measured with noise ``std_units`` (H, W) [units]: ``d + σ·n`` for the standard
    normal draws ``standard_normal`` (H, W) float32 (overwritten: it becomes the result), rounded
    to whole units if ``config.quantise_depth``, at least one unit, and back to ``Z = 1/(k·d)``."""
    measured = np.multiply(standard_normal, std_units, out=standard_normal)
    measured += disparity_units
    if config.quantise_depth:
        np.rint(measured, out=measured)
    np.maximum(measured, 1.0, out=measured)
    measured *= config.disparity_per_inverse_depth
    return np.reciprocal(measured, out=measured)


@functools.lru_cache(maxsize=8)
def _shifted_grids(height: int, width: int, dx: float, dy: float) -> tuple[np.ndarray, np.ndarray]:
    """Each depth pixel's sampling position before the jitter, ``(u − dx, v − dy)`` (H, W) float32
    each [px]; read-only (shared between frames)."""
    map_u = np.broadcast_to(np.arange(width, dtype=np.float32)[None, :] - np.float32(dx), (height, width)).copy()
    map_v = np.broadcast_to(np.arange(height, dtype=np.float32)[:, None] - np.float32(dy), (height, width)).copy()
    for grid in (map_u, map_v):
        grid.flags.writeable = False
    return map_u, map_v


def sensor_sampling_map(
    shape: tuple[int, int], config: CameraNoiseConfig, standard_normal_uv: np.ndarray | None
) -> np.ndarray:
    """The nearest-pixel ``cv2.remap`` map (H, W, 2) int16 [px]: the scene pixel ``(u, v)`` each
    depth pixel takes its reading from.

    The colour-depth misregistration shifts every sample by ``config.depth_shift_px``; the
    lateral noise jitters each by ``N(0, lateral_noise_px²)`` per axis (Nguyen et al. 2012), from
    ``standard_normal_uv`` (2, H, W) float32 standard normal draws (overwritten; ``None`` when
    ``lateral_noise_px`` is 0). The position is rounded to the nearest pixel (``cv2.remap``'s own
    rounding of float maps under ``INTER_NEAREST``).
    """
    height, width = shape
    grid_u, grid_v = _shifted_grids(height, width, *(float(c) for c in config.depth_shift_px))
    if config.lateral_noise_px > 0:
        if standard_normal_uv is None or standard_normal_uv.shape != (2, height, width):
            got = None if standard_normal_uv is None else standard_normal_uv.shape
            raise ValueError(f"standard_normal_uv must be (2, {height}, {width}) draws, got {got}")
        jittered = np.multiply(standard_normal_uv, np.float32(config.lateral_noise_px), out=standard_normal_uv)
        grid_u = np.add(jittered[0], grid_u, out=jittered[0])
        grid_v = np.add(jittered[1], grid_v, out=jittered[1])
    sampling_map, _ = cv2.convertMaps(grid_u, grid_v, cv2.CV_16SC2, nninterpolation=True)
    return sampling_map


def resample(image: np.ndarray, sampling_map: np.ndarray, fill: float | tuple[float, ...] = 0.0) -> np.ndarray:
    """``image`` (H, W) or (H, W, C ≤ 4) sampled at ``sampling_map`` (H, W, 2) int16 (from
    :func:`sensor_sampling_map`): a depth pixel takes one surface's values, never a blend of two;
    outside the image: ``fill`` (one value, or one per channel)."""
    border = fill if isinstance(fill, tuple) else (fill,) * 4
    return cv2.remap(
        image, sampling_map, None, interpolation=cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT, borderValue=border
    )
