"""Interaction (seed 001, section IV-B): hand goals from the object's pose, approach waypoints, the
touch test of eq. (10), and the offsets that bring a held can's straw to the mouth.

Transforms are 4x4 homogeneous matrices ``A_T_B`` (points of B expressed in A) [m], numpy arrays of
shape (4, 4); frames as in the paper: M the robot's CoM frame (x forward, y left, z up), C the
camera, O the object (B the can, F the forehead marker, A the arm), H the operating hand. Eq. (9):
the hand goal ``M_T_H* = M_T_C · C_T_O · O_T_H*``, with ``O_T_H* = I`` for grasping and touching
(the hand on the object). ``C_T_O`` comes from vision's object pose (the camera, not the map).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MOUTH_IN_MARKER_M = np.array([0.0, -0.07, -0.0805])
"""The user's mouth in the HMD marker's frame F (x to the marker's right seen from the front, y up,
z out of the marker) [m]: 7 cm below and 8 cm behind the marker's centre (sim/people.py's head)."""
SHORT_STRAW_TIP_FROM_GRIP_M = np.array([0.06, 0.0, 0.12])
"""A can's own short straw: its tip 12 cm above the grip (the can's top 6 cm above its middle, where
it is held, and 6 cm of bent straw) and 6 cm on, away from the robot, in M [m]. With it a seated
adult's mouth is out of the iCub's reach from every pose clear of the user (docs/planner.md)."""
STRAW_TIP_FROM_GRIP_M = np.array([0.12, 0.05, 0.22])
"""The deployment's long drinking tube (about 25 cm): its tip 22 cm above the grip, 12 cm on (away
from the robot) and 5 cm to the robot's left, in M [m]: for a robot at the user's front right
(the planner's M* for the head) the can stays ahead of the face and clear of the chest. The default: the scene change that puts the mouth in reach."""


def check_transform(t: np.ndarray, name: str) -> np.ndarray:
    """``t`` as a float (4, 4) rigid transform, or a ValueError naming ``name`` and what is wrong."""
    a = np.asarray(t, dtype=float)
    if a.shape != (4, 4) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be a finite 4x4 homogeneous transform, got shape {a.shape}")
    if not np.allclose(a[3], [0.0, 0.0, 0.0, 1.0], atol=1e-9):
        raise ValueError(f"{name}'s last row must be [0, 0, 0, 1], got {a[3].tolist()}")
    rot = a[:3, :3]
    if not np.allclose(rot.T @ rot, np.eye(3), atol=1e-6) or np.linalg.det(rot) < 0:
        raise ValueError(f"{name}'s rotation is not a rotation (orthonormal, det +1)")
    return a


def transform(rotation: np.ndarray | None = None, translation_m: np.ndarray | None = None) -> np.ndarray:
    """The (4, 4) transform of ``rotation`` (3, 3) and ``translation_m`` (3,) [m]."""
    t = np.eye(4)
    if rotation is not None:
        t[:3, :3] = rotation
    if translation_m is not None:
        t[:3, 3] = translation_m
    return t


def invert(t: np.ndarray) -> np.ndarray:
    """``B_T_A`` of ``A_T_B``."""
    a = check_transform(t, "transform")
    out = np.eye(4)
    out[:3, :3] = a[:3, :3].T
    out[:3, 3] = -a[:3, :3].T @ a[:3, 3]
    return out


def hand_goal(m_t_c: np.ndarray, c_t_o: np.ndarray, o_t_h: np.ndarray | None = None) -> np.ndarray:
    """Eq. (9): ``M_T_H* = M_T_C · C_T_O · O_T_H*`` (``O_T_H*`` = I: the hand on the object)."""
    goal = check_transform(m_t_c, "M_T_C") @ check_transform(c_t_o, "C_T_O")
    return goal if o_t_h is None else goal @ check_transform(o_t_h, "O_T_H*")


def approach_waypoints(m_t_h: np.ndarray, approach_m: np.ndarray) -> list[np.ndarray]:
    """Intermediate waypoints ``M_T_Hi`` before the goal: the pre-grasp, ``approach_m`` (3,) [m] off
    the goal in M (e.g. (−0.08, 0, 0.05): behind and above), same orientation; then the goal."""
    goal = check_transform(m_t_h, "M_T_H*")
    offset = np.asarray(approach_m, float)
    if offset.shape != (3,):
        raise ValueError(f"approach offset must be (3,) [m] in M, got shape {offset.shape}")
    pre = goal.copy()
    pre[:3, 3] += offset
    return [pre, goal]


@dataclass(frozen=True)
class RaiseArmWaypoints:
    """The raise-arm hand positions in M [m], (3,) each: ``above`` the forearm (the first waypoint,
    clear of it), ``touch`` (past its top surface by the press depth: the hand stops earlier, when
    eq. (10) fires), ``lifted`` (``touch`` raised along Z_M)."""

    above: np.ndarray
    touch: np.ndarray
    lifted: np.ndarray


def raise_arm_waypoints(
    forearm_top_m: np.ndarray, clearance_m: float = 0.08, press_depth_m: float = 0.03, lift_m: float = 0.15
) -> RaiseArmWaypoints:
    """Waypoints to touch the forearm from above, close on it and raise it (seed 001, Fig. 6)."""
    top = np.asarray(forearm_top_m, float)
    if top.shape != (3,) or not np.all(np.isfinite(top)):
        raise ValueError(f"forearm position must be a finite (3,) point in M [m], got {top!r}")
    if not (clearance_m > 0 and press_depth_m >= 0 and lift_m > 0):
        raise ValueError(
            f"need clearance > 0, press depth >= 0, lift > 0 [m]: {clearance_m}, {press_depth_m}, {lift_m}"
        )
    up = np.array([0.0, 0.0, 1.0])
    touch = top - press_depth_m * up
    return RaiseArmWaypoints(above=top + clearance_m * up, touch=touch, lifted=touch + lift_m * up)


def touch_contact(force_n: np.ndarray, threshold_n: float, bias_n: np.ndarray | None = None) -> bool:
    """Eq. (10): ``‖H_F_H‖ > τF``, the external wrench's force (3,) [N] on the hand, less ``bias_n``
    (3,) [N], the reading with the hand free (the sensor weighs the hand too)."""
    f = np.asarray(force_n, float)
    if f.shape != (3,) or not np.all(np.isfinite(f)):
        raise ValueError(f"wrist force must be a finite (3,) vector [N], got {f!r}")
    if not threshold_n > 0:
        raise ValueError(f"touch threshold τF must be > 0 [N], got {threshold_n}")
    external = f if bias_n is None else f - np.asarray(bias_n, float)
    return bool(np.linalg.norm(external) > threshold_n)


def mouth_in_robot(
    m_t_c: np.ndarray, c_t_f: np.ndarray, mouth_in_marker_m: np.ndarray = MOUTH_IN_MARKER_M
) -> np.ndarray:
    """The mouth (3,) in M [m] from the forehead marker's pose ``C_T_F`` seen by the camera."""
    m_t_f = hand_goal(m_t_c, c_t_f)
    return m_t_f[:3, :3] @ np.asarray(mouth_in_marker_m, float) + m_t_f[:3, 3]


def drink_hand_goal(
    mouth_m: np.ndarray, hand_rotation: np.ndarray, straw_tip_from_grip_m: np.ndarray = STRAW_TIP_FROM_GRIP_M
) -> np.ndarray:
    """``M_T_H*`` putting the straw's tip at ``mouth_m`` (3,) in M [m], the hand keeping
    ``hand_rotation`` (3, 3) (the can upright, as it was grasped)."""
    mouth = np.asarray(mouth_m, float)
    if mouth.shape != (3,) or not np.all(np.isfinite(mouth)):
        raise ValueError(f"mouth must be a finite (3,) point in M [m], got {mouth!r}")
    goal = transform(np.asarray(hand_rotation, float), mouth - np.asarray(straw_tip_from_grip_m, float))
    return check_transform(goal, "hand rotation")


def within_reach(point_m: np.ndarray, shoulder_m: np.ndarray, reach_m: float) -> bool:
    """Whether ``point_m`` (3,) lies within ``reach_m`` [m] of ``shoulder_m`` (3,), both in M; a goal
    beyond it fails with ``out_of_reach`` rather than straining the arm."""
    return bool(np.linalg.norm(np.asarray(point_m, float) - np.asarray(shoulder_m, float)) <= reach_m)
