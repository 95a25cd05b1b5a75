"""The eyes' command each tick: the VOR angles towards the plan's gaze point from the *measured*
torso and neck, with the servo's lag and inertia inverted on the angles' own derivatives.

Computed on the controller's own :class:`~services.limbs.kinematics.RobotKinematics` (a private
``MjData``), never the planner's: the planner may be computing the next goal's plan in its thread.
"""

from __future__ import annotations

import numpy as np

from services.limbs.kinematics import RobotKinematics
from services.limbs.vor import eye_angles_towards
from sim.joints import LIMB_JOINTS

_HEAD_CHAIN = LIMB_JOINTS["torso"] + LIMB_JOINTS["head"]


def eyes_towards(
    kinematics: RobotKinematics,
    point_m: np.ndarray,
    measured: dict[str, float],
    velocity: dict[str, float],
    ahead_s: float = 0.0,
) -> np.ndarray:
    """Eye angles (2,) [rad] towards ``point_m`` (3,) [m, chest frame] with torso and neck where
    they will be ``ahead_s`` [s] from the measurement (at their measured velocity)."""
    head = {n: measured.get(n, 0.0) + ahead_s * velocity.get(n, 0.0) for n in _HEAD_CHAIN}
    kinematics.set_joints(head | {j: 0.0 for j in LIMB_JOINTS["eyes"]})
    origin, rotation = kinematics.eyes_frame_chest()
    return eye_angles_towards(point_m, origin, rotation)


def eyes_led(
    kinematics: RobotKinematics,
    points_m: np.ndarray,
    index: int,
    measured: dict[str, float],
    velocity: dict[str, float],
    period_s: float,
    lead_s: float,
    time_constants_s: np.ndarray,
    inertia_terms_s2: np.ndarray,
) -> np.ndarray:
    """The eyes' command: the VOR angles at ``lead_s`` ahead towards sample ``index`` of
    ``points_m`` (n, 3), with the servo's lag and inertia inverted on the angles' own velocity and
    acceleration (central differences over ±1 tick of ``period_s``)."""
    dt = period_s
    last = len(points_m) - 1
    angles = [
        eyes_towards(
            kinematics, points_m[min(max(index + round(lead_s / dt) + k, 0), last)], measured, velocity, lead_s + k * dt
        )
        for k in (-1, 0, 1)
    ]
    rate = (angles[2] - angles[0]) / (2 * dt)
    acceleration = (angles[2] - 2 * angles[1] + angles[0]) / dt**2
    return angles[1] + time_constants_s * rate + inertia_terms_s2 * acceleration
