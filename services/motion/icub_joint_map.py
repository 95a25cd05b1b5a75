"""Head and torso orientations ↔ the iCub's neck and torso joint angles.

The model's orientations (torso in the actor/base frame, head in the torso frame; x forward,
y left, z up) become joint angles by decomposing each rotation in the order of the iCub's chain,
about its joint axes (read off the ``icub-models`` URDF at the zero posture, in Surrogate's base
frame; ``tests/test_motion_icub_joints.py`` checks them against MuJoCo):

- torso, root → chest: ``torso_pitch`` about +y (positive leans forward), ``torso_roll`` about −x,
  ``torso_yaw`` about −z (positive turns right): ``R = Ry(p) · Rx(−r) · Rz(−y)``;
- neck, chest → head: ``neck_pitch`` about −y (positive looks up), ``neck_roll`` about +x,
  ``neck_yaw`` about +z (positive turns left): ``R = Ry(−p) · Rx(r) · Rz(y)``.

Angles [rad]. Limits are the URDF's; :func:`clip_to_limits` says what it clipped.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from services.motion import quaternions as Q

TORSO_JOINTS = ("torso_pitch", "torso_roll", "torso_yaw")
NECK_JOINTS = ("neck_pitch", "neck_roll", "neck_yaw")
_TORSO_SIGNS = np.array([1.0, -1.0, -1.0])  # joint angle = sign · intrinsic Y, X, Z angle
_NECK_SIGNS = np.array([-1.0, 1.0, 1.0])
JOINT_LIMITS_RAD: dict[str, tuple[float, float]] = {
    "torso_pitch": (-0.349, 1.222),
    "torso_roll": (-0.524, 0.524),
    "torso_yaw": (-0.873, 0.873),
    "neck_pitch": (-0.698, 0.384),
    "neck_roll": (-0.349, 0.349),
    "neck_yaw": (-0.873, 0.873),
}
"""The URDF's joint ranges [rad] (icub-models iCubGazeboV2_5)."""


def _to_joints(q_xyzw: np.ndarray, signs: np.ndarray) -> np.ndarray:
    return np.asarray(Rotation.from_quat(Q.as_quaternions(q_xyzw)).as_euler("YXZ"), dtype=float) * signs[None, :]


def _to_quaternions(angles: np.ndarray, signs: np.ndarray) -> np.ndarray:
    a = np.atleast_2d(np.asarray(angles, float))
    if a.shape[1] != 3:
        raise ValueError(f"joint angles must have shape (n, 3) in chain order, got {np.shape(angles)}")
    q = np.asarray(Rotation.from_euler("YXZ", a * signs[None, :]).as_quat(), dtype=float)
    return np.where(q[:, 3:4] < 0, -q, q)


def torso_joints(torso_xyzw: np.ndarray) -> np.ndarray:
    """(n, 3) ``(torso_pitch, torso_roll, torso_yaw)`` [rad] of torso orientations (n, 4) in the base frame."""
    return _to_joints(torso_xyzw, _TORSO_SIGNS)


def neck_joints(head_xyzw: np.ndarray) -> np.ndarray:
    """(n, 3) ``(neck_pitch, neck_roll, neck_yaw)`` [rad] of head orientations (n, 4) in the torso frame."""
    return _to_joints(head_xyzw, _NECK_SIGNS)


def torso_orientation(joints_rad: np.ndarray) -> np.ndarray:
    """Torso orientations (n, 4) in the base frame of ``(torso_pitch, torso_roll, torso_yaw)`` (n, 3) [rad]."""
    return _to_quaternions(joints_rad, _TORSO_SIGNS)


def head_orientation(joints_rad: np.ndarray) -> np.ndarray:
    """Head orientations (n, 4) in the torso frame of ``(neck_pitch, neck_roll, neck_yaw)`` (n, 3) [rad]."""
    return _to_quaternions(joints_rad, _NECK_SIGNS)


def clip_to_limits(names: tuple[str, ...], angles_rad: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """``angles_rad`` (n, len(names)) clipped to :data:`JOINT_LIMITS_RAD`, and the names of the joints
    that were clipped anywhere."""
    a = np.atleast_2d(np.asarray(angles_rad, float))
    lo = np.array([JOINT_LIMITS_RAD[n][0] for n in names])
    hi = np.array([JOINT_LIMITS_RAD[n][1] for n in names])
    clipped = np.clip(a, lo, hi)
    return clipped, [n for j, n in enumerate(names) if np.any(clipped[:, j] != a[:, j])]
