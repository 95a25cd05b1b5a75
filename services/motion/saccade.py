"""Saccades: the main sequence (duration and peak velocity against amplitude) and a velocity profile
that meets both.

Main sequence, with amplitude ``A`` in degrees:

- duration ``D = 2.2 ms/° · A + 21 ms`` (the linear fit quoted by Carpenter, *Movements of the
  Eyes*, 2nd ed., 1988);
- peak velocity ``V = V_max (1 − exp(−A / C))`` (the exponential form of Baloh, Sills, Kumley &
  Honrubia, *Neurology* 25, 1975), with ``V_max = 500 °/s`` and ``C = 7°`` by default, inside the
  range reported for healthy adults; both are parameters.

Profile: the velocity ``v(τ) ∝ (τ (1 − τ))^m`` over normalised time ``τ = t / D`` (zero velocity
and acceleration at both ends for ``m ≥ 1``), with ``m`` chosen so the peak is ``V``; the ratio
``V·D/A`` of this family is ``4^(−m) / B(m+1, m+1)`` ≥ 1.5. Large saccades (≳ 30° with the
defaults) have flatter, skewed profiles than the family can draw: there ``m = 1`` and the peak is
``1.5 A / D``, a little above the main sequence (the duration is kept). Symmetric: the skew of
large saccades (van Opstal & van Gisbergen, *Vision Res.* 1987) is not modelled.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq
from scipy.special import beta, betainc

DURATION_SLOPE_S_PER_DEG = 0.0022
DURATION_INTERCEPT_S = 0.021
PEAK_VELOCITY_MAX_DEG_S = 500.0
PEAK_VELOCITY_CONSTANT_DEG = 7.0
MIN_SHAPE = 1.0


def main_sequence_duration_s(amplitude_deg: float) -> float:
    """Duration [s] of a saccade of ``amplitude_deg`` [°] (≥ 0)."""
    if not np.isfinite(amplitude_deg) or amplitude_deg < 0:
        raise ValueError(f"saccade amplitude must be a finite angle ≥ 0 deg, got {amplitude_deg}")
    return DURATION_SLOPE_S_PER_DEG * amplitude_deg + DURATION_INTERCEPT_S


def main_sequence_peak_velocity_deg_s(
    amplitude_deg: float,
    v_max_deg_s: float = PEAK_VELOCITY_MAX_DEG_S,
    constant_deg: float = PEAK_VELOCITY_CONSTANT_DEG,
) -> float:
    """Peak angular velocity [°/s] of a saccade of ``amplitude_deg`` [°] (≥ 0)."""
    if not np.isfinite(amplitude_deg) or amplitude_deg < 0:
        raise ValueError(f"saccade amplitude must be a finite angle ≥ 0 deg, got {amplitude_deg}")
    return float(v_max_deg_s * (1.0 - np.exp(-amplitude_deg / constant_deg)))


def _peak_ratio(shape: float) -> float:
    """``V·D/A`` of the profile ``(τ(1−τ))^shape``."""
    return float(0.25**shape / beta(shape + 1.0, shape + 1.0))


@dataclass(frozen=True)
class SaccadeProfile:
    """A saccade of ``amplitude_rad`` [rad] (signed, along one axis) over ``duration_s`` [s], with
    velocity shape exponent ``shape`` (see the module docstring)."""

    amplitude_rad: float
    duration_s: float
    shape: float

    @classmethod
    def from_main_sequence(cls, amplitude_rad: float) -> SaccadeProfile:
        """The main-sequence saccade of a signed amplitude [rad]."""
        a_deg = abs(float(np.rad2deg(amplitude_rad)))
        duration = main_sequence_duration_s(a_deg)
        if a_deg == 0.0:
            return cls(0.0, duration, MIN_SHAPE)
        ratio = main_sequence_peak_velocity_deg_s(a_deg) * duration / a_deg
        shape = MIN_SHAPE if ratio <= _peak_ratio(MIN_SHAPE) else brentq(lambda m: _peak_ratio(m) - ratio, 1.0, 50.0)
        return cls(float(amplitude_rad), duration, float(shape))

    @property
    def peak_velocity_rad_s(self) -> float:
        return abs(self.amplitude_rad) / self.duration_s * _peak_ratio(self.shape)

    def position(self, t_s: np.ndarray) -> np.ndarray:
        """Displacement [rad] from the saccade's start at times ``t_s`` (n,) [s] after its onset
        (0 before, the amplitude after)."""
        tau = np.clip(np.asarray(t_s, float) / self.duration_s, 0.0, 1.0)
        return self.amplitude_rad * betainc(self.shape + 1.0, self.shape + 1.0, tau)

    def velocity(self, t_s: np.ndarray) -> np.ndarray:
        """Angular velocity [rad/s] at times ``t_s`` (n,) [s] after onset."""
        tau = np.asarray(t_s, float) / self.duration_s
        inside = (tau > 0) & (tau < 1)
        base = np.where(inside, np.clip(tau, 0, 1) * (1 - np.clip(tau, 0, 1)), 0.0)
        norm = beta(self.shape + 1.0, self.shape + 1.0) * self.duration_s
        return self.amplitude_rad * base**self.shape / norm
