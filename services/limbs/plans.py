"""One goal → each limb's whole reference trajectory, computed once when the goal arrives.

``human_like`` follows the human model (:class:`~services.motion.human_model.HumanMotionModel`):
neck and torso joints from its head and torso orientations (the iCub joint map), the wrist path
mapped into the iCub's workspace by equal normalised coordinates and followed by the 7 arm joints
(IK with the torso moving as the model says), the eyes on the fixations sampled from its gaze
chain, joined by main-sequence saccades.

``minimum_jerk`` is the baseline, as iKin does it: only the final wrist point is used, reached by
a straight minimum-jerk path from the same start; the IK chain includes the torso (so the torso's
reference is the IK's, the same in the arm and the torso process); the head turns to each
fixation with iKinGazeCtrl's minimum-jerk neck (0.75 s) and the eyes with its 0.25 s. Both styles
use the same fixation sequence and duration (the paper keeps the saccades the same).

Every process builds the same plan from the same goal: the computation is deterministic (the
fixations are drawn from ``np.random.default_rng([goal seed, action index])``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from scipy.signal import butter, sosfiltfilt

from services.limbs.arm_ik import WristIk
from services.limbs.gaze_plan import gaze_points
from services.limbs.kinematics import RobotKinematics
from services.motion.actions import ALL_ACTIONS, Action
from services.motion.baseline_model import baseline_demonstration
from services.motion.gaze_chain import Fixation
from services.motion.human_model import HumanMotionModel
from services.motion.icub_joint_map import clip_to_limits, neck_joints, torso_joints
from services.motion.minimum_jerk import minimum_jerk_path
from services.motion.scene_geometry import robot_targets
from services.motion.task_conditioned import TaskConditionedModel
from services.motion.workspace_map import WorkspaceMap
from sim.joints import HOME_POSTURE, LIMB_JOINTS

STYLES = ("human_like", "minimum_jerk")
ARM_SMOOTHING_HZ = 10.0
"""Cut-off of the zero-phase low-pass on the arm's joint path after the IK [Hz]: where the wrist
path leaves the reach the per-sample solutions chatter between branches; on reachable paths it
moves the planned wrist by at most 0.7 mm (the mapped human paths; 6 Hz cost 1.5 mm)."""


def smooth_joint_path(q_rad: np.ndarray, period_s: float, cutoff_hz: float = ARM_SMOOTHING_HZ) -> np.ndarray:
    """A joint path (n, k) [rad] sampled every ``period_s`` [s] through a zero-phase 4th-order
    Butterworth low-pass at ``cutoff_hz`` [Hz], the ends padded by odd reflection (about the end
    value: it keeps the end points and slopes, where even reflection, a flat extension, moved the
    first sample's wrist by 0.8-1.3 mm on five of the six mapped human paths)."""
    sos = butter(2, cutoff_hz, fs=1.0 / period_s, output="sos")
    return np.asarray(sosfiltfilt(sos, q_rad, axis=0, padtype="odd"))


@dataclass(frozen=True)
class ActionPlan:
    """References of one goal at ``period_s`` from onset, sample ``i`` at ``i · period_s`` [s].

    ``joints_rad``: limb → (n, k) [rad] in :data:`sim.joints.LIMB_JOINTS` order, for the limbs the
    plan was built for (see :meth:`MotionPlanner.plan`'s ``limb``; eyes never: they
    follow ``gaze_points_m`` (n, 3) [m, chest frame] through the VOR each tick). ``wrist_m`` (n, 3)
    [m]: the wrist reference the arm's IK follows; ``ik_error_m`` (n,) [m] what the IK leaves.
    """

    action: Action
    style: str
    period_s: float
    joints_rad: dict[str, np.ndarray]
    gaze_points_m: np.ndarray
    wrist_m: np.ndarray
    ik_error_m: np.ndarray
    fixations: tuple[Fixation, ...]
    clipped: tuple[str, ...] = field(default=())

    @property
    def n_samples(self) -> int:
        return len(self.gaze_points_m)

    @property
    def duration_s(self) -> float:
        return (self.n_samples - 1) * self.period_s


class MotionPlanner:
    """Builds :class:`ActionPlan` s from a fitted human model on the iCub's kinematics."""

    def __init__(
        self,
        human_model: HumanMotionModel,
        kinematics: RobotKinematics,
        period_s: float = 0.005,
        conditioned: dict[str, TaskConditionedModel] | None = None,
    ) -> None:
        self.human_model = human_model
        self.conditioned = conditioned or {}
        """Action kind → task-conditioned model, for goals at any seat bearing (beyond the paper)."""
        self.kinematics = kinematics
        self.period_s = period_s
        self.workspace = WorkspaceMap()
        kinematics.reset()
        origin, _ = kinematics.eyes_frame_chest()
        self.eyes_at_rest_m = origin
        arm, torso = LIMB_JOINTS["right_arm"], LIMB_JOINTS["torso"]
        # heavier damping for the arm alone: where the human torso leaves the goal out of reach it
        # keeps the solutions smooth and nearer (P1: 78 mm short instead of 102 with λ = 0.01)
        self.arm_ik = WristIk(kinematics, arm, damping_m=0.06)
        self.chain_ik = WristIk(kinematics, arm + torso)
        self.reach_ik = WristIk(kinematics, arm + torso, rest_gain=0.0, max_iterations=300)
        self._cached = lru_cache(maxsize=16)(self._plan)

    def fixations(self, action: Action, seed: int, duration_s: float | None = None) -> tuple[Fixation, ...]:
        """The fixation sequence of a goal: sampled from the model's gaze chain of the action's kind
        over ``duration_s`` [s] (default: the action's)."""
        duration = self.human_model.action_model(action).duration_s if duration_s is None else duration_s
        chain = self.human_model.gaze_chains_[action.kind]
        rng = np.random.default_rng([seed, ALL_ACTIONS.index(action)])
        return tuple(chain.sample(duration, rng))

    def plan(
        self,
        action: Action,
        style: str,
        seed: int = 0,
        wrist_goal_m: tuple[float, float, float] | None = None,
        limb: str | None = None,
        seat_bearing_rad: float | None = None,
    ) -> ActionPlan:
        """The plan of one goal (cached). ``wrist_goal_m`` (chest frame [m]) replaces the action's
        final wrist point; only the baseline takes one (it is all iKin is given). ``limb`` (one of
        eyes, head, torso, right_arm) computes only what that limb needs: the arm's IK is skipped
        for the eyes and the head, and for the human-like torso (``joints_rad`` then lacks it and
        ``ik_error_m`` is NaN). ``seat_bearing_rad`` (human-like only) serves a partner anywhere on
        the arc through the task-conditioned model."""
        if style not in STYLES:
            raise ValueError(f"style {style!r} is not one of {list(STYLES)}")
        if wrist_goal_m is not None and style != "minimum_jerk":
            raise ValueError(
                "a wrist point is a goal for the minimum_jerk baseline only: the human-like controller "
                "follows the model's path to the action's own goal"
            )
        if seat_bearing_rad is not None:
            if style != "human_like":
                raise ValueError("a seat bearing is a goal for the human-like style only")
            if action.kind not in self.conditioned:
                raise ValueError(
                    f"no task-conditioned model of {action.kind!r}: start the controller with --conditioned"
                )
            robot_targets(action, seat_bearing_rad)  # refuses a bearing off the arc, saying so
        return self._cached(action, style, seed, wrist_goal_m, limb, seat_bearing_rad)

    def reach_error_m(self, wrist_goal_m: np.ndarray) -> float:
        """How far [m] the arm and torso together (iKin's chain) stay from ``wrist_goal_m`` (3,) [m]
        at best, from the home posture and two other starts (0: reachable)."""
        self.kinematics.reset()
        arm = LIMB_JOINTS["right_arm"]
        home = np.array([HOME_POSTURE.get(j, 0.0) for j in arm] + [0.0, 0.0, 0.0])
        lo, hi = self.kinematics.limits(arm + LIMB_JOINTS["torso"])
        starts = [home, 0.5 * (lo + hi), lo + 0.25 * (hi - lo)]
        best = min(self.reach_ik.solve(np.asarray(wrist_goal_m, float), q).error_m for q in starts)
        self.kinematics.reset()
        return best

    def _wrist_errors(self, wrist_m: np.ndarray, torso_rad: np.ndarray, arm_rad: np.ndarray) -> np.ndarray:
        """Distance (n,) [m] of the wrist, by forward kinematics of the planned joints, from ``wrist_m`` (n, 3)."""
        names = LIMB_JOINTS["torso"] + LIMB_JOINTS["right_arm"]
        joints = np.hstack([torso_rad, arm_rad])
        out = np.empty(len(wrist_m))
        for i in range(len(wrist_m)):
            self.kinematics.set_joints(dict(zip(names, joints[i], strict=True)))
            out[i] = np.linalg.norm(self.kinematics.site_position_chest() - wrist_m[i])
        return out

    def _plan(
        self,
        action: Action,
        style: str,
        seed: int,
        wrist_goal_m: tuple[float, float, float] | None,
        limb: str | None,
        seat_bearing_rad: float | None = None,
    ) -> ActionPlan:
        if seat_bearing_rad is None:
            human = self.human_model.trajectory(action, 1.0 / self.period_s)
            fixations = self.fixations(action, seed)
        else:
            human = self.conditioned[action.kind].trajectory(seat_bearing_rad, 1.0 / self.period_s)  # type: ignore[assignment]
            fixations = self.fixations(action, seed, float(human.time_s[-1]))
        t = human.time_s
        targets = robot_targets(action, seat_bearing_rad)
        wrist_human = self.workspace.human_to_robot(human.wrist_m)
        arm, torso_names = LIMB_JOINTS["right_arm"], LIMB_JOINTS["torso"]
        self.kinematics.reset()
        home_arm = np.array([HOME_POSTURE.get(j, 0.0) for j in arm])
        if style == "human_like":
            head, clipped_head = clip_to_limits(LIMB_JOINTS["head"], neck_joints(human.head_xyzw))
            torso, clipped_torso = clip_to_limits(torso_names, torso_joints(human.torso_xyzw))
            wrist = wrist_human
            arm_q = self.arm_ik.track(wrist, home_arm, torso_names, torso)[0] if limb in (None, "right_arm") else None
        else:
            duration = float(t[-1])
            baseline = baseline_demonstration(action, fixations, duration, 1.0 / self.period_s)
            head, clipped_head = clip_to_limits(LIMB_JOINTS["head"], neck_joints(baseline.head_xyzw[: len(t)]))
            clipped_torso = []
            goal = targets.wrist_goal_m if wrist_goal_m is None else np.asarray(wrist_goal_m, float)
            wrist = minimum_jerk_path(wrist_human[0], goal, t, duration)
            if limb in (None, "right_arm", "torso"):
                chain_q, _ = self.chain_ik.track(wrist, np.concatenate([home_arm, np.zeros(3)]))
                chain_q = smooth_joint_path(chain_q, self.period_s)
                arm_q, torso = chain_q[:, : len(arm)], chain_q[:, len(arm) :]
            else:
                arm_q, torso = None, None
        if style == "human_like" and arm_q is not None:
            arm_q = smooth_joint_path(arm_q, self.period_s)
        errors = np.full(len(t), np.nan)
        if arm_q is not None and torso is not None:
            errors = self._wrist_errors(wrist, torso, arm_q)
        self.kinematics.reset()
        joints = {"head": head}
        joints |= {"torso": torso} if torso is not None else {}
        joints |= {"right_arm": arm_q} if arm_q is not None else {}
        points = gaze_points(fixations, targets, t, self.eyes_at_rest_m, style)
        return ActionPlan(
            action=action,
            style=style,
            period_s=self.period_s,
            joints_rad=joints,
            gaze_points_m=points,
            wrist_m=wrist,
            ik_error_m=errors,
            fixations=fixations,
            clipped=tuple(clipped_head) + tuple(clipped_torso),
        )
