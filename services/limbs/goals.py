"""Checking a motion goal where it enters a limb controller: a goal is accepted or refused with a
message that says what was wrong and what was expected (the message goes out on ``motion/status``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from schemas.planner import MotionGoal
from services.motion.actions import ACTION_KINDS, SIDES, Action

GOAL_FRAMES = ("", "chest")
"""Frames a goal's ``pose`` may be given in (empty: the chest frame at rest)."""


class GoalRefused(ValueError):
    """A goal this controller will not start; ``str(error)`` is the status detail."""


@dataclass(frozen=True)
class CheckedGoal:
    """A goal that passed :func:`check_goal`: its action, style, start [ns of sim time], fixation
    seed and, if given, the final wrist point (3,) [m] in the chest frame."""

    goal_id: str
    action: Action
    style: str
    start_ns: int
    seed: int
    wrist_goal_m: tuple[float, float, float] | None
    seat_bearing_rad: float | None = None


def check_goal(goal: MotionGoal, limb: str, now_ns: int) -> CheckedGoal:
    """The goal as this controller will run it, or :class:`GoalRefused` naming what is wrong."""
    if goal.limb != limb:
        raise GoalRefused(f"goal {goal.goal_id!r} is for limb {goal.limb!r}, this controller drives {limb!r}")
    if goal.action not in ACTION_KINDS:
        raise GoalRefused(
            f"action {goal.action!r} is not one this controller knows: expected one of {list(ACTION_KINDS)}"
        )
    if goal.side not in SIDES:
        raise GoalRefused(f"side {goal.side!r} is not one of {list(SIDES)}")
    start_ns = now_ns if goal.start_time_ns is None else goal.start_time_ns
    if start_ns < now_ns:
        raise GoalRefused(
            f"start time {start_ns * 1e-9:.3f} s is in the past (sim time is {now_ns * 1e-9:.3f} s): "
            "send a start time at or after the current sim time"
        )
    wrist_goal: tuple[float, float, float] | None = None
    if goal.pose is not None:
        if goal.header.frame_id not in GOAL_FRAMES:
            raise GoalRefused(
                f"goal pose in frame {goal.header.frame_id!r}: expected the chest frame ({list(GOAL_FRAMES)})"
            )
        p = goal.pose.position
        wrist_goal = (p.x, p.y, p.z)
        if not np.all(np.isfinite(wrist_goal)):
            raise GoalRefused(f"goal pose position {wrist_goal} is not finite")
    if goal.seat_bearing_rad is not None and goal.style != "human_like":
        raise GoalRefused("a seat bearing is a goal for style 'human_like' only (the task-conditioned model)")
    action = Action(goal.action, goal.side)  # type: ignore[arg-type]
    return CheckedGoal(goal.goal_id, action, goal.style, start_ns, goal.seed, wrist_goal, goal.seat_bearing_rad)
