"""The hand's waypoints of each interaction (seed 001, IV-B and V), as wrist goals for the arm.

Every interaction sets desired hand poses ``ᴹT*_H = ᴹT_C · ᶜT_O`` (eq. 9) from vision's newest
sighting of the object in the camera frame (not the map: it is more accurate), with intermediate
waypoints where needed. The arm controller takes a wrist point in the chest frame at rest
(:func:`~services.planner.percepts.base_to_chest`), so a palm target becomes a wrist target
through the palm's offset from the wrist as the hand is oriented now (the baseline controls the
wrist's position only).

- ``grasp``: behind the object, then on it (the armed hand closes on contact), then lift it a
  little to carry it;
- ``give`` (drink): in front of the mouth, then the can's centre at the mouth target (the mouth
  from the HMD marker, the straw offset below it);
- ``touch`` (raise-arm): above the forearm (first waypoint), then down through it, stopping on the
  wrist force (eq. 10; the executor watches it);
- ``lift``: up from the touch by ``lift_m`` (third waypoint); ``lower``: back to the touch;
  ``return``: back to the first waypoint.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from services.planner.interaction import STRAW_TIP_FROM_GRIP_M, raise_arm_waypoints
from services.planner.percepts import Percepts, base_to_chest
from services.planner.task_machine import Action
from services.vision.user_head import HEAD_IN_MARKER_M, MOUTH_IN_MARKER_M

log = logging.getLogger("surrogate.planner")
MOUTH_IN_HEAD_M = MOUTH_IN_MARKER_M - HEAD_IN_MARKER_M
"""The mouth in the head detection's frame (the HMD marker's axes at the head centre) (3,) [m]."""


@dataclass(frozen=True)
class Waypoint:
    wrist_in_chest_m: tuple[float, float, float]
    duration_s: float
    stop_on_force: bool = False


@dataclass
class ArmParams:
    """Lengths [m], times [s], forces [N] of the interactions."""

    approach_m: float = 0.08
    """How far behind the object (towards the robot) the hand comes first."""
    carry_lift_m: float = 0.05
    straw_offset_m: tuple[float, float, float] = tuple(float(v) for v in -STRAW_TIP_FROM_GRIP_M)  # type: ignore[assignment]
    """The can's centre (the grip) relative to the mouth, base axes: the straw's tip at the mouth
    (:data:`~services.planner.interaction.STRAW_TIP_FROM_GRIP_M`)."""
    above_forearm_m: float = 0.08
    through_forearm_m: float = 0.03
    lift_m: float = 0.15
    touch_force_n: float = 3.0
    """τF of eq. (10)."""
    move_s: float = 2.0
    sighting_max_age_s: float = 1.0
    use_memory: bool = True
    """Beyond the paper: with the head at rest the iCub's camera cannot see the can or the forearm
    from where it interacts (docs/assist.md), so vision's map memory stands in for the sighting."""
    status_timeout_s: float = 2.0
    close_timeout_s: float = 2.0
    """The gripper must hold what it closed on within this long [s]."""
    motion_slack_s: float = 3.0
    memory: dict[str, np.ndarray] = field(default_factory=dict)
    """Points of the current interaction kept for the later actions (first waypoint, touch)."""


def locate(
    percepts: Percepts, object_id: str, now_s: float, params: ArmParams, offset_m: np.ndarray | None = None
) -> np.ndarray:
    """A point of ``object_id`` in base (3,) [m]: from a sighting within ``sighting_max_age_s`` (eq. 9,
    the camera), else (``use_memory``) from vision's map memory through odometry, else
    :class:`LookupError`."""
    if percepts.seen_within(object_id, round(now_s * 1e9), params.sighting_max_age_s):
        point = percepts.in_base(object_id, offset_m)
        if point is not None:
            return point
    if params.use_memory:
        point = percepts.in_base_from_memory(object_id, offset_m)
        if point is not None:
            log.info("%s is not in view: its map memory through odometry stands in for the camera", object_id)
            return point
    raise LookupError(f"no sighting of {object_id!r} within {params.sighting_max_age_s:.1f} s and no memory of it")


def _wrist(palm_in_base: np.ndarray, percepts: Percepts) -> tuple[float, float, float]:
    w = base_to_chest(palm_in_base - percepts.palm_from_wrist())
    return (float(w[0]), float(w[1]), float(w[2]))


def sequence_for(action: Action, percepts: Percepts, params: ArmParams, now_s: float) -> list[Waypoint]:
    """The waypoints of ``action``; :class:`LookupError` when what it needs has not been seen."""
    kind, move = action.kind, params.move_s
    if kind == "grasp":
        obj = locate(percepts, action.object_id, now_s, params)
        behind = obj - np.array([params.approach_m, 0.0, 0.0])
        lifted = obj + np.array([0.0, 0.0, params.carry_lift_m])
        return [Waypoint(_wrist(p, percepts), move) for p in (behind, obj, lifted)]
    if kind == "give":
        mouth = locate(percepts, action.target, now_s, params, MOUTH_IN_HEAD_M)
        can = mouth + np.asarray(params.straw_offset_m)
        before = can - np.array([params.approach_m, 0.0, 0.0])
        return [Waypoint(_wrist(before, percepts), move), Waypoint(_wrist(can, percepts), move)]
    if kind == "touch":
        forearm = locate(percepts, action.target, now_s, params)
        points = raise_arm_waypoints(forearm, params.above_forearm_m, params.through_forearm_m, params.lift_m)
        first, second = _wrist(points.above, percepts), _wrist(points.touch, percepts)
        params.memory["first"] = np.array(first)
        return [Waypoint(first, move), Waypoint(second, move, stop_on_force=True)]
    hand = percepts.hand_point_in_chest()
    if hand is None:
        raise LookupError("no sim/tf of the hand yet")
    if kind == "lift":
        params.memory["touch"] = hand.copy()
        up = hand + np.array([0.0, 0.0, params.lift_m])
        return [Waypoint((float(up[0]), float(up[1]), float(up[2])), move)]
    if kind in ("lower", "return"):
        point = params.memory.get("touch" if kind == "lower" else "first")
        if point is None:
            raise LookupError(f"no remembered waypoint to {kind} to")
        return [Waypoint((float(point[0]), float(point[1]), float(point[2])), move)]
    raise ValueError(f"no arm sequence for action {kind!r}")
