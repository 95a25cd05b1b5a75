"""The planner's state and the motion goals it sends to the per-limb controllers."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from schemas.base import Pose, Stamped
from schemas.robot import LimbGroup

MotionStyle = Literal["human_like", "minimum_jerk"]


class PlannerState(Stamped):
    """Task state machine: where the task stands and what it is about."""

    state: str
    """e.g. ``idle``, ``object_manipulation``, ``directional_navigation``, ``body_parts``,
    ``targeted_navigation``, ``grasping``, ``touching``, ``giving``, ``done``, ``failed``."""
    target: str = ""
    phase: str = ""
    detail: str = ""
    display: Literal["objects", "directions", "body_parts", "none"] = "none"
    """What the HMD offers in this state: a stimulus over each recognised object in ``offer``
    (``objects``, ``body_parts``), the fixed directional stimuli (``directions``), or only
    ``stop`` (``none``)."""
    offer: list[str] = []
    """Stimulus targets on offer: object ids (``can``), body parts (``user_head``,
    ``user_forearm``), directions (``forward``, ``left``, ``right``), ``stop``."""
    reason: str = ""
    """Why the robot stopped, in a ``failed`` (or halted) state: ``bci_timeout``,
    ``detection_lost``, ``grasp_slipped``, ``out_of_reach``, ``stop_selected``, ..."""


class MotionGoal(Stamped):
    """A goal for one limb controller: joint targets or a Cartesian pose, over a duration."""

    goal_id: str
    limb: LimbGroup
    style: MotionStyle = "minimum_jerk"
    action: Literal["reach", "place", "give", "look", "hold", "retract"] = "reach"
    side: Literal["left", "centre", "right", ""] = ""
    duration_s: Annotated[float, Field(gt=0)] = 1.0
    joint_names: list[str] = []
    joint_positions: list[float] = []
    pose: Pose | None = None
    """Cartesian target of the limb's end frame in ``header.frame_id``."""
    start_time_ns: Annotated[int, Field(ge=0)] | None = None
    """Common start time [ns of sim time]: every limb of one goal starts its trajectory at this
    instant (``None``: at the controller's next tick). A start already past is refused."""
    seat_bearing_rad: float | None = None
    """Beyond the paper: the partner's seat bearing from the table centre [rad], positive to the
    actor's left, anywhere on the arc between S3 and S1 (``None``: the seat of ``side``). Human-like
    controllers with a task-conditioned model only."""
    seed: Annotated[int, Field(ge=0)] = 0
    """Seeds whatever the goal samples (the fixation sequence of the gaze chain); the same for
    every limb of one goal, so eyes and head agree on where to look."""


class MotionStatus(Stamped):
    """Progress of a motion goal, reported by the limb controller that owns it."""

    goal_id: str
    limb: LimbGroup
    state: Literal["accepted", "running", "succeeded", "failed", "cancelled", "refused", "holding"]
    """``refused``: the goal was never started (``detail`` says why); ``holding``: the controller
    holds its posture (no joint states, or no goal) and says why in ``detail``."""
    progress: Annotated[float, Field(ge=0, le=1)] = 0.0
    detail: str = ""
