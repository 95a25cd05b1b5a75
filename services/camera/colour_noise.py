"""Colour sensor noise: photon shot noise and read noise of a CMOS camera, then 8-bit rounding.

For a pixel value ``s`` [DN] the noise variance is ``shot_noise_dn·s + read_noise_dn²`` (shot
noise is Poisson in electrons, so its variance in DN grows linearly with the signal; read noise
is signal-independent), each channel independently.
"""

from __future__ import annotations

import numpy as np


def colour_noise_std_dn(signal_dn: np.ndarray, shot_noise_dn: float, read_noise_dn: float) -> np.ndarray:
    """σ [DN] of the noise on a pixel of value ``signal_dn`` (any shape) [DN, 0-255]."""
    return np.sqrt(shot_noise_dn * np.maximum(signal_dn, 0.0) + read_noise_dn**2)


def add_colour_noise(
    rgb: np.ndarray, shot_noise_dn: float, read_noise_dn: float, rng: np.random.Generator
) -> np.ndarray:
    """``rgb`` (H, W, 3) [DN, uint8 or float] with shot and read noise, rounded to uint8.

    σ is looked up per 8-bit level (a float input, e.g. a blurred image, is rounded first).
    """
    levels = rgb if rgb.dtype == np.uint8 else np.clip(np.rint(rgb), 0, 255).astype(np.uint8)
    sigma_of_level = colour_noise_std_dn(np.arange(256, dtype=np.float32), shot_noise_dn, read_noise_dn)
    noise = rng.standard_normal(levels.shape, dtype=np.float32)
    noise *= sigma_of_level.astype(np.float32)[levels]
    noise += rgb
    return np.clip(np.rint(noise), 0, 255).astype(np.uint8)
