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
    """``rgb`` (H, W, 3) [DN, uint8 or float] with shot and read noise, rounded to uint8."""
    signal = rgb.astype(np.float32)
    sigma = colour_noise_std_dn(signal, shot_noise_dn, read_noise_dn)
    noisy = signal + sigma * rng.standard_normal(signal.shape, dtype=np.float32)
    return np.clip(np.rint(noisy), 0, 255).astype(np.uint8)
