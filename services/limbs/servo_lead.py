"""Servo-lag compensation: what to command so the joint, not only the command, follows a reference.

Each simulated joint is a position servo ``τ = kp (q* − q) − kv q̇`` (:func:`sim.joints.servo_gains`,
gravity fed forward by the sim). With the link's inertia small against the damping, the joint
answers its target as a first-order lag ``T q̇ + q = q*`` with ``T = kv / kp`` (neck and torso
0.05 s, shoulder and elbow 0.04 s, wrist 0.02 s, eyes 0.02 s), and a command sent at tick ``k``
is applied from the next sim step on and held for a tick (``delay_s``: one tick, 5 ms, measured best of 0, 2.5 and 5 ms on the head, torso and arm in the closed loop). Inverting both::

    q*(t) = q_ref(t + d) + T · q̇_ref(t + d)

so the joint follows ``q_ref`` with neither the lag nor the delay, as long as the reference is
smooth (its velocity is taken by central differences on the precomputed trajectory).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from sim.joints import servo_gains


def servo_time_constants_s(joints: Sequence[str]) -> np.ndarray:
    """First-order time constants ``kv / kp`` (k,) [s] of the joints' servos."""
    return np.array([servo_gains(j).kv / servo_gains(j).kp for j in joints])


def lead_compensated(
    reference_rad: np.ndarray, period_s: float, time_constants_s: np.ndarray, delay_s: float
) -> np.ndarray:
    """Commands (n, k) [rad] for a reference (n, k) [rad] sampled every ``period_s`` [s], for servos
    with time constants (k,) [s] applied ``delay_s`` [s] after they are sent. The last sample is
    held beyond the end."""
    ref = np.asarray(reference_rad, float)
    if ref.ndim != 2 or len(ref) < 2:
        raise ValueError(f"reference must have shape (n >= 2, k) [rad], got {ref.shape}")
    tau = np.asarray(time_constants_s, float)
    if tau.shape != (ref.shape[1],) or np.any(tau < 0):
        raise ValueError(f"need one non-negative time constant per joint ({ref.shape[1]}), got {tau!r}")
    if not period_s > 0 or delay_s < 0:
        raise ValueError(f"need period_s > 0 and delay_s >= 0, got {period_s} and {delay_s}")
    velocity = np.gradient(ref, period_s, axis=0)
    velocity[-1] = 0.0  # the reference rests at its end
    t = np.arange(len(ref)) * period_s
    shifted = np.clip(t + delay_s, 0.0, t[-1])
    lead = np.column_stack([np.interp(shifted, t, ref[:, j]) for j in range(ref.shape[1])])
    lead_velocity = np.column_stack([np.interp(shifted, t, velocity[:, j]) for j in range(ref.shape[1])])
    return lead + tau[None, :] * lead_velocity
