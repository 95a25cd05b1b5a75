"""Colour sensor noise: photon shot noise and read noise of a CMOS camera, then 8-bit rounding.

For a pixel value ``s`` [DN] the noise variance is ``shot_noise_dn·s + read_noise_dn²`` (shot
noise is Poisson in electrons, so its variance in DN grows linearly with the signal; read noise
is signal-independent), each channel independently.
"""

from __future__ import annotations

import functools

import cv2
import numpy as np


def colour_noise_std_dn(signal_dn: np.ndarray, shot_noise_dn: float, read_noise_dn: float) -> np.ndarray:
    """σ [DN] of the noise on a pixel of value ``signal_dn`` (any shape) [DN, 0-255]."""
    return np.sqrt(shot_noise_dn * np.maximum(signal_dn, 0.0) + read_noise_dn**2)


@functools.lru_cache(maxsize=8)
def _std_of_level_dn(shot_noise_dn: float, read_noise_dn: float) -> np.ndarray:
    """σ [DN] of every 8-bit level 0-255, (256,) float32 (read-only: shared)."""
    table = colour_noise_std_dn(np.arange(256, dtype=np.float32), shot_noise_dn, read_noise_dn).astype(np.float32)
    table.flags.writeable = False
    return table


def add_colour_noise(
    rgb: np.ndarray, shot_noise_dn: float, read_noise_dn: float, standard_normal: np.ndarray
) -> np.ndarray:
    """``rgb`` (H, W, 3) [DN, uint8 or float] with shot and read noise, rounded to uint8.

    ``standard_normal`` (H, W, 3) float32: the frame's standard normal draws, one per pixel and
    channel (overwritten). σ is looked up per 8-bit level (a float input, e.g. a blurred image,
    is rounded first); the noisy value ``rgb + σ·n`` is rounded to the nearest level and
    saturated to 0-255.
    """
    if standard_normal.shape != rgb.shape or standard_normal.dtype != np.float32:
        raise ValueError(
            f"standard_normal must be float32 with the rgb's shape {rgb.shape}, "
            f"got {standard_normal.dtype} {standard_normal.shape}"
        )
    levels = rgb if rgb.dtype == np.uint8 else np.clip(np.rint(rgb), 0, 255).astype(np.uint8)
    noise = np.multiply(
        standard_normal, cv2.LUT(levels, _std_of_level_dn(shot_noise_dn, read_noise_dn)), out=standard_normal
    )
    return cv2.add(rgb, noise, dtype=cv2.CV_8U)  # round to nearest (ties to even) and saturate, in one pass
