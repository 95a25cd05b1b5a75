"""The lead-in before a goal's start and the lead-out after its end: the joints enter and leave
the plan *moving as the plan does*, so its first and last samples carry no step.

The lead-out is the same story at the other end: the model's trajectories end still moving
(0.5-3 °/s) and the plan's last sample used to be held, a velocity step (and, through the lag
compensation's ``T q̇`` term, a command step) right at the end of Table I's window. The
reference now continues for :data:`LEAD_OUT_S` past the end by a quintic that brings it to rest.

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

LEAD_OUT_S = 0.3
"""How long the reference runs on after the plan's end, coming to rest [s]."""
SETTLE_S = 0.3
"""The last part of a lead-in, after the move from the held posture has come to rest near the
plan's first sample: the servo settles (the torso lagged its fast lead-ins by 0.1 s, with the arm
held out) before the gentle start into the plan's velocity [s]."""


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
    over ``T``); a degree-7 polynomial ending with zero jerk, or with the reference's jerk, measured
    the same in the in-process loop (torso Table I give centre 0.19-0.21 against 0.22, place left
    1.29-1.35 against 1.32), so the simpler one stays."""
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


def lead_out(reference_rad: np.ndarray, n_samples: int, period_s: float) -> np.ndarray:
    """Samples (n_samples, k) [rad] at ``(i + 1) · period_s`` after the reference's last sample of
    the quintic that leaves it with its velocity and acceleration there (one-sided differences)
    and comes to rest at ``n_samples · period_s``, at ``p + v T / 2 + a T² / 12``."""
    if n_samples < 1:
        raise ValueError(f"a lead-out needs at least one sample, got {n_samples}")
    r = np.asarray(reference_rad, float)[::-1]
    v, a = start_derivatives(r, period_s)
    v = -v  # the reversed reference's start is the end, running backwards
    p0 = r[0]
    T = n_samples * period_s
    end = p0 + v * T / 2 + a * T**2 / 12
    # p(s) = p0 + v s + a s² / 2 + c3 s³ + c4 s⁴ + c5 s⁵; at s = T: end, at rest
    system = np.array([[T**3, T**4, T**5], [3 * T**2, 4 * T**3, 5 * T**4], [6 * T, 12 * T**2, 20 * T**3]])
    rhs = np.vstack([end - p0 - v * T - a * T**2 / 2, -v - a * T, -a])
    c3, c4, c5 = np.linalg.solve(system, rhs)
    s = (np.arange(1, n_samples + 1) * period_s)[:, None]
    return p0 + v * s + a * s**2 / 2 + c3 * s**3 + c4 * s**4 + c5 * s**5


def settled_lead_in(held_rad: np.ndarray, reference_rad: np.ndarray, n_samples: int, period_s: float) -> np.ndarray:
    """A lead-in (n_samples, k) [rad] in two parts when there is time: a quintic from ``held_rad``
    to rest at ``p0 − v0 S / 2 + a0 S² / 12`` (the plan's first sample, velocity and acceleration),
    then over the last :data:`SETTLE_S` (``S``) the :func:`lead_in` from there into the plan;
    shorter than twice ``S``: :func:`lead_in` alone."""
    settle = round(SETTLE_S / period_s)
    if n_samples < 2 * settle:
        return lead_in(held_rad, reference_rad, n_samples, period_s)
    r = np.asarray(reference_rad, float)
    v0, a0 = start_derivatives(r, period_s)
    S = settle * period_s
    waypoint = r[0] - v0 * S / 2 + a0 * S**2 / 12
    move = lead_in(held_rad, np.repeat(waypoint[None, :], 4, axis=0), n_samples - settle, period_s)
    return np.vstack([move, lead_in(waypoint, r, settle, period_s)])
