"""What a goal needs before a limb can run it: its plan and the limb's servo commands, or why it is
refused (a wrist point out of reach, a seat off the arc).

:func:`prepare_goal` is the slow part of taking a goal (the arm's IK over the whole path); the
controller runs it in its planning thread, so it touches only the planner (and its kinematics,
which nothing else uses meanwhile) and constant parameters.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.limbs.goals import CheckedGoal, GoalRefused
from services.limbs.plans import ActionPlan, MotionPlanner
from services.limbs.preroll import LEAD_OUT_S, lead_out
from services.limbs.rate_limits import JointRateLimits, limit_path
from services.limbs.servo_lead import lead_compensated

REACH_TOLERANCE_M = 0.01
"""A wrist goal the arm and torso cannot bring the wrist within this distance of is refused [m]."""


@dataclass(frozen=True)
class PreparedGoal:
    """A goal's ``plan`` and the limb's ``commands`` (n, k) [rad] (joints only: the eyes compute
    theirs each tick, so theirs is (n, 0))."""

    plan: ActionPlan
    commands: np.ndarray
    reference: np.ndarray
    """(n + m, k) [rad]: the limb's reference (the plan's n samples and m of lead-out,
    :func:`~services.limbs.preroll.lead_out`) after the rate limits, the one ``commands`` compensate."""


def prepare_goal(
    checked: CheckedGoal,
    planner: MotionPlanner,
    limb: str,
    limits: JointRateLimits,
    period_s: float,
    delay_s: float,
    time_constants_s: np.ndarray,
    inertia_terms_s2: np.ndarray,
) -> PreparedGoal | GoalRefused:
    """The plan of ``checked`` for ``limb`` and its reference through the rate ``limits`` and the
    servo-lag compensation (:func:`~services.limbs.servo_lead.lead_compensated`), or the refusal."""
    if checked.wrist_goal_m is not None:
        error = planner.reach_error_m(np.asarray(checked.wrist_goal_m))
        if error > REACH_TOLERANCE_M:
            return GoalRefused(
                f"target {np.round(checked.wrist_goal_m, 3).tolist()} m (chest frame) is out of reach: "
                f"arm and torso together stay {100 * error:.1f} cm from it (tolerance "
                f"{100 * REACH_TOLERANCE_M:.0f} cm)"
            )
    try:
        plan = planner.plan(
            checked.action,
            checked.style,
            checked.seed,
            checked.wrist_goal_m,
            limb,
            checked.seat_bearing_rad,
        )
    except ValueError as exc:  # a seat off the arc, no conditioned model
        return GoalRefused(str(exc))
    if limb == "eyes":
        empty = np.zeros((plan.n_samples, 0))
        return PreparedGoal(plan, empty, empty)
    planned = plan.joints_rad[limb]
    ending = lead_out(planned, round(LEAD_OUT_S / period_s), period_s)  # past the end, to rest
    reference = limit_path(np.vstack([planned, ending]), limits, period_s)
    commands = lead_compensated(reference, period_s, time_constants_s, delay_s, inertia_terms_s2)
    return PreparedGoal(plan, commands, reference)
