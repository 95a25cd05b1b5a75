"""The lead-in before a goal's start: from the posture held to the plan's first sample, arriving
*moving as the plan does*.

The human model's trajectories do not start at rest: the GMR's mean leaves its first sample at a
few degrees per second (0.6-7 °/s for head and torso) and with some acceleration. A blend that
arrives at the first sample at rest (the minimum-jerk blend of the first controllers) leaves the
joint a velocity step to take at the start, which the servo turns into a burst of jerk right at
motion onset, where Table I's integral starts (96 % of the measured torso jerk of give centre lay
in its first 0.15 s). Here the lead-in is a quintic in the *reference*, from the held posture at
rest to the first sample with the plan's velocity and acceleration there, and the servo-lag
compensation runs over lead-in and plan together, so the commands are continuous across the start.
"""

from __future__ import annotations

import numpy as np


def start_derivatives(reference_rad: np.ndarray, period_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Velocity (k,) [rad/s] and acceleration (k,) [rad/s²] of ``reference_rad`` (n ≥ 4, k) at its
    first sample (one-sided second-order differences)."""
    r = np.asarray(reference_rad, float)
    if r.ndim != 2 or len(r) < 4:
        raise ValueError(f"reference must have shape (n >= 4, k) [rad], got {r.shape}")
    velocity = (-3 * r[0] + 4 * r[1] - r[2]) / (2 * period_s)
    acceleration = (2 * r[0] - 5 * r[1] + 4 * r[2] - r[3]) / period_s**2
    return velocity, acceleration


def lead_in(held_rad: np.ndarray, reference_rad: np.ndarray, n_samples: int, period_s: float) -> np.ndarray:
    """Samples (n_samples, k) [rad] at ``i · period_s``, i = 0 … n_samples − 1, of the quintic that
    leaves ``held_rad`` (k,) at rest (zero velocity and acceleration) and reaches the reference's
    first sample at ``n_samples · period_s`` with its velocity and acceleration there.

    A quintic ends with a jerk step at the start (as large as ``60 Δ / T³`` for a lead-in of ``Δ``
    over ``T``); a degree-7 polynomial matching the jerk too was tried and measured worse in the
    in-process loop (torso Table I give right 0.64 against 0.12, place right 0.45 against 0.22):
    the reference's jerk at its first sample, by one-sided differences, is not a good target."""
    if n_samples < 1:
        raise ValueError(f"a lead-in needs at least one sample, got {n_samples}")
    held = np.asarray(held_rad, float)
    r = np.asarray(reference_rad, float)
    v1, a1 = start_derivatives(r, period_s)
    T = n_samples * period_s
    # p(s) = held + c3 s³ + c4 s⁴ + c5 s⁵ on s ∈ [0, T]: value, velocity and acceleration at s = T
    system = np.array([[T**3, T**4, T**5], [3 * T**2, 4 * T**3, 5 * T**4], [6 * T, 12 * T**2, 20 * T**3]])
    c3, c4, c5 = np.linalg.solve(system, np.vstack([r[0] - held, v1, a1]))
    s = (np.arange(n_samples) * period_s)[:, None]
    return held[None, :] + c3[None, :] * s**3 + c4[None, :] * s**4 + c5[None, :] * s**5
