"""Human movement profiles the generator composes: an asymmetric speed profile and bumps for
curved paths, and the head's share of a gaze shift.

- Speed: the progress ``s(τ)`` along the path is the regularised incomplete beta function
  ``I_τ(a, b)``: a bell-shaped speed profile with finite support, its peak at
  ``τ* = (a − 1) / (a + b − 2)``. With ``a < b`` the peak comes before mid-movement and the
  deceleration lasts longer than the acceleration, as measured in human reaching (a finite-support
  stand-in for the log-normal speed profiles of Plamondon, *Biol. Cybern.* 1995); ``a, b ≥ 3`` keep
  the jerk finite at both ends. Minimum jerk is symmetric (``τ* = 0.5``).
- Head share: for a gaze shift of amplitude ``A`` the head turns ``max(0, |A| − A₀) · g``, the eyes
  making up the rest: the head's contribution grows with gaze amplitude (Guitton & Volle,
  *J. Neurophysiol.* 1987, in humans), roughly linearly past a threshold (the form Freedman &
  Sparks, *J. Neurophysiol.* 1997, fitted in monkeys).
"""

from __future__ import annotations

import numpy as np
from scipy.special import betainc

SPEED_SHARPNESS = 9.0
"""``a + b`` of the speed profiles: larger is more peaked."""


def beta_progress(tau: np.ndarray, peak_fraction: float, sharpness: float = SPEED_SHARPNESS) -> np.ndarray:
    """Progress (n,) in [0, 1] at normalised times ``tau`` (n,) (clamped to [0, 1]) of a speed profile
    peaking at ``peak_fraction`` of the movement."""
    if not 0.2 <= peak_fraction <= 0.8:
        raise ValueError(f"speed peak must lie in [0.2, 0.8] of the movement, got {peak_fraction}")
    a = 1.0 + peak_fraction * (sharpness - 2.0)
    b = sharpness - a
    return np.asarray(betainc(a, b, np.clip(np.asarray(tau, float), 0.0, 1.0)))


def bump(s: np.ndarray) -> np.ndarray:
    """``sin(π s)``: zero at both ends of the path, 1 at its middle (s in [0, 1])."""
    return np.sin(np.pi * np.clip(np.asarray(s, float), 0.0, 1.0))


def early_bump(s: np.ndarray) -> np.ndarray:
    """A bump peaking at a third of the path, ``((27/4) s (1 − s)²)²`` (zero with zero slope at both
    ends, max 1): the lift over the table comes early and leaves the start and end tangents alone."""
    s = np.clip(np.asarray(s, float), 0.0, 1.0)
    return (6.75 * s * (1.0 - s) ** 2) ** 2


def head_share_rad(gaze_amplitude_rad: float, threshold_rad: float, gain: float) -> float:
    """The head's part [rad] (signed) of a gaze shift of ``gaze_amplitude_rad`` [rad]."""
    return float(np.sign(gaze_amplitude_rad) * max(0.0, abs(gaze_amplitude_rad) - threshold_rad) * gain)
