"""Where the seed-000 targets lie in the actor's chest frame, for the iCub and for a human actor.

The iCub's targets come from :mod:`sim.layout` and :mod:`sim.people` (the robot at
``ACTOR_STANCE``, facing the round table): the placing spots P1-P3, the partners' heads and
receiving hands, and where the object starts. The human actor's scene is the same scene scaled
about the shoulders by ``L_human / L_robot`` (:class:`~services.motion.workspace_map.WorkspaceMap`),
so a human path mapped into the robot's workspace ends where the robot's targets are.
All points [m] in the chest frame (x forward, y left, z up).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.motion.actions import PARTNER_OF_SIDE, SPOT_OF_SIDE, Action, Side
from services.motion.workspace_map import ICUB_CHEST_IN_BASE_M, WorkspaceMap
from sim import layout as L
from sim.people import HEAD_CENTRE, SHOULDER, arm_points

BASE_HEIGHT_M = 0.64
"""The iCub's base frame above the floor on the planar base (feet hovering 1 cm) [m]; 1 cm lower standing on a free base."""
WRIST_ABOVE_SPOT_M = 0.09
"""Wrist height above the table when the held can stands on a spot [m] (robot scale)."""
HANDOVER_REACH = 0.85
"""For giving, the wrist is held out to this fraction of the arm's length from the shoulder (0.8
left the arm 1 cm short of S1's handover: folded across the body, the elbow runs out of range)."""
OBJECT_START_ROBOT_M = np.array([0.11, -0.07, -0.17])
"""The wrist holding the object at motion onset (after the grasp, in front of the right side) [m]
((0.17, −0.10, −0.18) until the placing spots came nearer: it lay 3 cm from P3, so placing right
hardly moved; then (0.11, −0.07, −0.21), in the same direction from the chest (32° right) but
nearer the body, where the right hand lay 15-32 mm inside the round table's top at the start of
every plan: the table held the arm 1-3° off its reference, the wrist 10-15 mm off the path at
onset; 4 cm higher the hand clears the table along all twelve plans)."""


def _chest_origin_world() -> np.ndarray:
    s = L.ACTOR_STANCE
    offset = np.array(
        [
            np.cos(s.yaw) * ICUB_CHEST_IN_BASE_M[0] - np.sin(s.yaw) * ICUB_CHEST_IN_BASE_M[1],
            np.sin(s.yaw) * ICUB_CHEST_IN_BASE_M[0] + np.cos(s.yaw) * ICUB_CHEST_IN_BASE_M[1],
            ICUB_CHEST_IN_BASE_M[2],
        ]
    )
    return np.array([s.x, s.y, BASE_HEIGHT_M]) + offset


def world_to_chest(p_world: np.ndarray) -> np.ndarray:
    """A world point (3,) [m] in the iCub's chest frame at ``ACTOR_STANCE`` [m]."""
    d = np.asarray(p_world, float) - _chest_origin_world()
    c, s = np.cos(L.ACTOR_STANCE.yaw), np.sin(L.ACTOR_STANCE.yaw)
    return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]])


def _seat_point(stance: L.Stance, local: np.ndarray) -> np.ndarray:
    c, s = np.cos(stance.yaw), np.sin(stance.yaw)
    return np.array([stance.x + c * local[0] - s * local[1], stance.y + s * local[0] + c * local[1], local[2]])


@dataclass(frozen=True)
class ActionTargets:
    """What one action looks at and where the wrist goes, in one actor's chest frame [m]."""

    object_m: np.ndarray
    """Wrist at motion onset, holding the object (3,)."""
    wrist_goal_m: np.ndarray
    """Final wrist point (3,): above the placing spot, or held out towards the partner."""
    final_m: np.ndarray
    """Placing spot (3,) (placing only; the handover point for giving)."""
    face_m: np.ndarray
    """The partner's head (3,)."""
    hand_m: np.ndarray
    """The partner's receiving hand (3,)."""

    def point_of(self, gaze_target: str) -> np.ndarray:
        """Where a gaze target of the chain (object, face, hand, final) is (3,) [m]."""
        points = {"object": self.object_m, "face": self.face_m, "hand": self.hand_m, "final": self.final_m}
        if gaze_target not in points:
            raise ValueError(f"gaze target {gaze_target!r} is not one of {list(points)}")
        return points[gaze_target]


def seat_bearing_of_side(side: Side) -> float:
    """Bearing of the side's partner seat from the table centre, positive to the actor's left [rad]."""
    return float(L.PARTNER_BEARINGS_RAD[PARTNER_OF_SIDE[side]])


def _spot_at(seat_bearing_rad: float) -> np.ndarray:
    """The placing spot in front of a partner seated at ``seat_bearing_rad``: the layout's spots scaled
    in bearing (P1 at 35° for S1 at 75°), at the layout's reach, on the table top (world) [m]."""
    ratio = L.PLACING_BEARINGS_RAD["P1"] / L.PARTNER_BEARINGS_RAD["S1"]
    bearing = L.ACTOR_STANCE.yaw + ratio * seat_bearing_rad
    s = L.ACTOR_STANCE
    return np.array(
        [s.x + L.PLACING_REACH * np.cos(bearing), s.y + L.PLACING_REACH * np.sin(bearing), L.ROUND_TABLE_TOP_Z]
    )


def _seat_at(seat_bearing_rad: float) -> L.Stance:
    bearing = L.ACTOR_STANCE.yaw + seat_bearing_rad
    cx, cy = L.ROUND_TABLE_CENTRE
    return L.Stance(
        cx + L.PARTNER_DISTANCE * np.cos(bearing), cy + L.PARTNER_DISTANCE * np.sin(bearing), bearing + np.pi
    )


def robot_targets(action: Action, seat_bearing_rad: float | None = None) -> ActionTargets:
    """Targets of ``action`` for the iCub at ``ACTOR_STANCE``, chest frame [m]. ``seat_bearing_rad``
    (from the table centre, positive left; default: the side's seat S1/S2/S3) places the partner
    anywhere on the arc of seats; the placing spot follows it."""
    if seat_bearing_rad is None:
        spot = world_to_chest(np.array(L.placing_spot(SPOT_OF_SIDE[action.side])))
        seat = L.partner_seat(PARTNER_OF_SIDE[action.side])
    else:
        limit = L.PARTNER_BEARINGS_RAD["S1"]
        if not -limit - 1e-9 <= seat_bearing_rad <= limit + 1e-9:
            raise ValueError(
                f"seat bearing {np.rad2deg(seat_bearing_rad):.1f}° is off the arc of seats "
                f"[{-np.rad2deg(limit):.0f}°, {np.rad2deg(limit):.0f}°]"
            )
        spot, seat = world_to_chest(_spot_at(seat_bearing_rad)), _seat_at(seat_bearing_rad)
    face = world_to_chest(_seat_point(seat, HEAD_CENTRE))
    hand = world_to_chest(_seat_point(seat, arm_points(SHOULDER * np.array([1.0, -1.0, 1.0]))[2]))
    arm = WorkspaceMap()
    shoulder = np.asarray(arm.robot_shoulder_m)
    if action.kind == "place":
        goal = spot + np.array([0.0, 0.0, WRIST_ABOVE_SPOT_M])
    else:
        towards = (hand - shoulder) / np.linalg.norm(hand - shoulder)
        goal = shoulder + HANDOVER_REACH * arm.robot_arm_length_m * towards
    final = spot if action.kind == "place" else goal
    return ActionTargets(OBJECT_START_ROBOT_M.copy(), goal, final, face, hand)


def human_targets(
    action: Action, workspace: WorkspaceMap | None = None, seat_bearing_rad: float | None = None
) -> ActionTargets:
    """The same targets for the human actor: the robot's scene scaled about the shoulders [m]."""
    ws = workspace or WorkspaceMap()
    r = robot_targets(action, seat_bearing_rad)
    return ActionTargets(*(ws.robot_to_human(p) for p in (r.object_m, r.wrist_goal_m, r.final_m, r.face_m, r.hand_m)))


def target_bearing_rad(action: Action, seat_bearing_rad: float | None = None) -> float:
    """Bearing of the action's goal (placing spot or partner's hand) from the chest, positive left [rad]."""
    t = robot_targets(action, seat_bearing_rad)
    p = t.final_m if action.kind == "place" else t.hand_m
    return float(np.arctan2(p[1], p[0]))
