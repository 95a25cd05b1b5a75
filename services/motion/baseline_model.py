"""The baseline's reference motion, as iKin would produce it, for one action (pure, no controller).

The iCub's default controllers are given only the final wrist point and the gaze target:

- the wrist follows a Cartesian minimum-jerk path from where it is to the final point
  (:func:`~services.motion.minimum_jerk.minimum_jerk_path`) over ``duration_s``;
- the gaze goes to the target with iKinGazeCtrl's defaults (:func:`~services.motion.minimum_jerk.minimum_jerk_gaze`:
  neck 0.75 s, eyes 0.25 s) when the gaze shifts, the head ending pointed at it (no human share);
- the torso is whatever the inverse kinematics makes of it (iKin's chain includes it), so this
  module leaves it at rest: the running baseline's torso comes from its IK, not from here.

The fixation sequence is the human model's, as the paper keeps "the saccadic eye movements"
the same for both controllers; here the head turns to each fixation target in turn.
Human scale, actor frame (as the demonstrations), so the observer and the Table I measure can
compare it with the human model; map the wrist to the robot with
:class:`~services.motion.workspace_map.WorkspaceMap`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from services.motion import quaternions as Q
from services.motion.actions import Action
from services.motion.demonstrations.demonstration import Demonstration
from services.motion.demonstrations.generator import EYES_ABOVE_SHOULDERS_M
from services.motion.gaze_chain import Fixation
from services.motion.minimum_jerk import minimum_jerk_gaze, minimum_jerk_path
from services.motion.scene_geometry import human_targets


def _direction(p: np.ndarray) -> np.ndarray:
    d = p - np.array([0.0, 0.0, EYES_ABOVE_SHOULDERS_M])
    return np.array([np.arctan2(d[1], d[0]), np.arctan2(d[2], np.hypot(d[0], d[1]))])


def baseline_demonstration(
    action: Action,
    fixations: Sequence[Fixation],
    duration_s: float,
    sample_rate_hz: float = 200.0,
    wrist_goal_m: np.ndarray | None = None,
) -> Demonstration:
    """The baseline's motion of ``action`` over ``duration_s`` [s]: minimum-jerk wrist to
    ``wrist_goal_m`` (3,) [m] (default: the action's goal), head by minimum-jerk gaze shifts to each
    fixation's target at its start, torso at rest; returned as a :class:`Demonstration` (source
    ``baseline``)."""
    if not fixations:
        raise ValueError("the baseline needs the fixation sequence its gaze follows (the human model's)")
    targets = human_targets(action)
    goal = targets.wrist_goal_m if wrist_goal_m is None else np.asarray(wrist_goal_m, float)
    t = np.arange(int(np.floor(duration_s * sample_rate_hz)) + 1) / sample_rate_hz
    wrist = minimum_jerk_path(targets.object_m, goal, t, duration_s)
    neck = np.tile(_direction(targets.point_of(fixations[0].target)), (len(t), 1))
    for f in fixations[1:]:
        after = t >= f.start_s
        start, goal_dir = neck[np.argmax(after)].copy(), _direction(targets.point_of(f.target))
        shift, _ = minimum_jerk_gaze(start, goal_dir, t[after] - f.start_s)
        neck[after] = shift
    # neck (azimuth, elevation) → head yaw (left) and pitch (down)
    head = Q.from_euler_ypr(np.column_stack([neck[:, 0], -neck[:, 1], np.zeros(len(t))]))
    torso = np.tile([0.0, 0.0, 0.0, 1.0], (len(t), 1))
    return Demonstration(
        action=action,
        sample_rate_hz=sample_rate_hz,
        wrist_m=wrist,
        head_xyzw=head,
        torso_xyzw=torso,
        fixations=tuple(
            Fixation(f.target, f.start_s, min(f.end_s, float(t[-1]))) for f in fixations if f.start_s < t[-1]
        ),
        trial_id=f"baseline-{action.key}",
        source="baseline",
        goal_m=goal,
    )
