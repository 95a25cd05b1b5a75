"""Servo-lag compensation: what to command so the joint, not only the command, follows a reference.

Each simulated joint is a position servo ``τ = kp (q* − q) − kv q̇`` (:func:`sim.joints.servo_gains`,
gravity fed forward by the sim) on a link of inertia ``I`` (armature plus the reflected link
inertia, the diagonal of MuJoCo's mass matrix at home): ``I q̈ + kv q̇ + kp q = kp q*``. To first
order it is a lag ``T q̇ + q = q*`` with ``T = kv / kp`` (neck 0.03 s, torso 0.019 s, shoulder and
elbow 0.04 s, wrist 0.02 s, eyes 0.02 s); the inertia adds ``(I / kp) q̈`` (0.06-2 ms², which
matters for the eyes' saccades and the head's gaze shifts). A command sent at tick ``k``
is applied from the next sim step on and held for a tick (``delay_s``: one tick, 5 ms, measured best of 0, 2.5 and 5 ms on the head, torso and arm in the closed loop). Inverting both::

    q*(t) = q_ref(t + d) + T · q̇_ref(t + d) + (I / kp) · q̈_ref(t + d)

so the joint follows ``q_ref`` with neither the lag nor the delay, as long as the reference is
smooth (its velocity is taken by central differences on the precomputed trajectory).
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from sim.joints import servo_gains


def servo_time_constants_s(joints: Sequence[str]) -> np.ndarray:
    """First-order time constants ``kv / kp`` (k,) [s] of the joints' servos."""
    return np.array([servo_gains(j).kv / servo_gains(j).kp for j in joints])


def servo_inertia_terms_s2(model: mujoco.MjModel, data: mujoco.MjData, joints: Sequence[str]) -> np.ndarray:
    """``I / kp`` (k,) [s²] of the joints' servos, ``I`` the mass matrix's diagonal at ``data``'s posture."""
    mujoco.mj_forward(model, data)
    mass = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, mass)
    dofs = [model.jnt_dofadr[model.joint(j).id] for j in joints]
    return np.array([mass[d, d] / servo_gains(j).kp for d, j in zip(dofs, joints, strict=True)])


def lead_compensated(
    reference_rad: np.ndarray,
    period_s: float,
    time_constants_s: np.ndarray,
    delay_s: float,
    inertia_terms_s2: np.ndarray | None = None,
) -> np.ndarray:
    """Commands (n, k) [rad] for a reference (n, k) [rad] sampled every ``period_s`` [s], for servos
    with time constants (k,) [s] and inertia terms ``I / kp`` (k,) [s²] (default 0: first order)
    applied ``delay_s`` [s] after they are sent. The last sample is held beyond the end."""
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
    out = lead + tau[None, :] * lead_velocity
    if inertia_terms_s2 is not None:
        inertia = np.asarray(inertia_terms_s2, float)
        if inertia.shape != tau.shape or np.any(inertia < 0):
            raise ValueError(f"need one non-negative inertia term per joint ({ref.shape[1]}), got {inertia!r}")
        acceleration = np.gradient(velocity, period_s, axis=0)
        acceleration[-1] = 0.0
        lead_acceleration = np.column_stack([np.interp(shifted, t, acceleration[:, j]) for j in range(ref.shape[1])])
        out = out + inertia[None, :] * lead_acceleration
    return out
