"""Carries out the task machine's actions on the robot: the base velocity request, arm goals, the
gripper; and reports back the events the machine waits for.

One behaviour runs at a time (a new action replaces it):

- ``navigate_directional``: the fixed command of eq. (3), requested every control tick (the walking
  controller applies it at the end of the step);
- ``navigate_targeted``: :class:`~services.planner.targeted.TargetedNavigator` on the robot's pose and
  the target's map pose (vision's memory: the target need not stay in view), frozen once M* is
  within ``freeze_within_m`` (beyond the paper: vision's estimate of the forearm moves by about a
  centimetre between detections, which 5 cm from M* swings α by 10° and more; raise-arm seed 0
  pivoted 27 s there and never arrived); once arrived it asks
  for ``stop`` and reports ``navigation_done`` when that stop is in force (one walking step later);
- the arm actions (``grasp``, ``give``, ``touch``, ``lift``, ``lower``, ``return``): a sequence of
  wrist waypoints (:mod:`services.planner.arm_sequences`) sent one by one as minimum-jerk goals to
  ``motion/goal/right_arm``, each after the previous one succeeded; ``touch`` ends early when
  ‖ᴴF_H‖ > τF (eq. 10) and holds where the hand is;
- ``halt``: stop the base; the arm holds where it is.

Events (:class:`Event`) go back to :class:`~services.planner.task_machine.TaskMachine`:
``navigation_done``, ``grasp_closed``, ``touch``, ``motion_done``, ``detection_lost``, and
``failure`` with a reason of :data:`~services.planner.task_machine.FAILURE_REASONS`.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field, replace

import numpy as np

from services.planner.arm_sequences import ArmParams, Waypoint, sequence_for
from services.planner.commands import STOP, BaseCommand
from services.planner.directional import directional_command
from services.planner.geometry import Pose2D
from services.planner.percepts import Percepts
from services.planner.targeted import TargetedNavigator, TargetedParams, TargetedStep, desired_pose, params_for
from services.planner.task_machine import Action

log = logging.getLogger("surrogate.planner")
HAND = "right"
COMFORT_CENTRE = "user_head"
"""Γ is centred on the user's head, also when the target is the forearm (``params_for``)."""


@dataclass(frozen=True)
class Event:
    kind: str
    """``navigation_done``, ``grasp_closed``, ``touch``, ``motion_done``, ``detection_lost``, ``failure``."""
    reason: str = ""


@dataclass(frozen=True)
class ArmGoal:
    goal_id: str
    wrist_in_chest_m: tuple[float, float, float]
    duration_s: float


@dataclass
class Outbox:
    """What one control tick sends."""

    velocity: BaseCommand | None = None
    arm_goals: list[ArmGoal] = field(default_factory=list)
    grasps: list[str] = field(default_factory=list)
    """``grasp`` / ``release`` for the right hand."""
    events: list[Event] = field(default_factory=list)
    phase: str = ""
    navigation: TargetedStep | None = None


@dataclass
class _Arm:
    waypoints: list[Waypoint]
    index: int = 0
    goal_id: str = ""
    sent_s: float = 0.0
    closed_reported: bool = False


def clear_of_comfort(
    params: TargetedParams, target: Pose2D, centre: Pose2D, margin_m: float = 0.02
) -> TargetedParams | None:
    """``params`` with M* moved along its side until it lies ``margin_m`` outside Γ (centred on
    ``centre``, radius R), or ``None`` if no distance up to 1 m does."""
    for step in range(0, 51):
        d = params.desired_distance_m + 0.02 * step
        candidate = replace(params, desired_distance_m=d)
        if desired_pose(target, candidate).distance_to(centre) >= params.comfort_radius_m + margin_m:
            return candidate
    return None


class Executor:
    def __init__(
        self,
        targeted: dict[str, TargetedParams] | None = None,
        arm: ArmParams | None = None,
        step_period_s: float = 0.7,
    ) -> None:
        self.targeted_params = targeted or {}
        """Parameters by target; a target not listed takes the iCub's (:func:`params_for`)."""
        self.arm_params = arm or ArmParams()
        self.step_period_s = step_period_s
        self.action: Action = Action("none")
        self._command: BaseCommand = STOP
        self._navigator: TargetedNavigator | None = None
        self._frozen: tuple[Pose2D, Pose2D | None] | None = None
        self.freeze_within_m = 0.15
        """Beyond the paper: once M* is this near, the target's (and Γ's centre's) pose is frozen
        (see :meth:`_navigate`)."""
        self._arrived_s: float | None = None
        self._arm: _Arm | None = None
        self._goal_counter = 0
        self._pending_grasp: list[str] = []
        self._closing_since_s = 0.0

    # -- starting actions -------------------------------------------------------------------------
    def start(self, action: Action, now_s: float, percepts: Percepts) -> list[Event]:
        """Begin ``action`` (``none`` keeps the current behaviour); returns events it fails with at once."""
        kind = action.kind
        if kind == "none":
            return []
        self.action = action
        self._navigator, self._arrived_s, self._frozen = None, None, None
        if kind == "navigate_directional":
            self._command, self._arm = directional_command(action.direction or "stop"), self._arm  # type: ignore[arg-type]
            return []
        self._command = STOP
        if kind == "halt":
            self._arm = None
            return []
        if kind == "navigate_targeted":
            self._navigator = TargetedNavigator(
                self.params_for(action.target), body_part=action.target.startswith("user_")
            )
            return []
        if kind == "hold":
            self._arm = None  # the controller holds the last goal's end; the machine times the hold
            return []
        if kind in ("grasp", "give", "touch", "lift", "lower", "return", "close_gripper"):
            if kind in ("grasp", "close_gripper"):
                self._pending_grasp.append("grasp")
            if kind == "close_gripper":
                self._arm, self._closing_since_s = None, now_s
                return []
            try:
                waypoints = sequence_for(action, percepts, self.arm_params, now_s)
            except LookupError as exc:  # no fresh sighting of what the hand must go to
                log.warning("%s: %s", kind, exc)
                return [Event("detection_lost", str(exc))]
            self._arm = _Arm(waypoints)
            return []
        log.warning("action %r is not one this executor carries out", kind)
        return []

    def params_for(self, target: str) -> TargetedParams:
        if target in self.targeted_params:
            return self.targeted_params[target]
        return params_for(target) if target.startswith("user_") else TargetedParams()

    # -- the control tick -------------------------------------------------------------------------
    def step(self, now_s: float, percepts: Percepts) -> Outbox:
        out = Outbox()
        out.grasps, self._pending_grasp = self._pending_grasp, []
        if self._navigator is not None:
            self._navigate(now_s, percepts, out)
        else:
            out.velocity = self._command
        if self._arm is not None:
            self._run_arm(now_s, percepts, out)
        if self.action.kind == "close_gripper":
            if percepts.holding.get(HAND):
                out.events.append(Event("grasp_closed"))
                self.action = Action("hold")
            elif now_s - self._closing_since_s > self.arm_params.close_timeout_s:
                log.warning(
                    "the gripper did not close on %s within %.1f s", self.action.target, self.arm_params.close_timeout_s
                )
                out.events.append(Event("failure", "motion_failed"))
                self.action = Action("hold")
        return out

    def _navigate(self, now_s: float, percepts: Percepts, out: Outbox) -> None:
        assert self._navigator is not None
        target = percepts.target(self.action.target)
        if percepts.robot is None or target is None:
            out.velocity = STOP
            out.events.append(Event("failure", "navigation_failed"))
            self._navigator = None
            return
        centre = percepts.target(COMFORT_CENTRE) if self._navigator.body_part else None
        if self._frozen is not None:  # near M*: a re-detection's centimetre must not move it
            target, centre = self._frozen
        try:
            step = self._navigator.step(percepts.robot, target, centre)
        except ValueError as exc:  # M* inside Γ on these estimates: move M* out along its side, once
            cleared = clear_of_comfort(self._navigator.params, target, centre) if centre is not None else None
            if cleared is None or self._navigator.params.desired_distance_m == cleared.desired_distance_m:
                log.warning("targeted navigation to %s: %s", self.action.target, exc)
                out.velocity = STOP
                out.events.append(Event("failure", "navigation_failed"))
                self._navigator = None
                return
            log.warning("%s: M* moved to %.3f m from the %s so that it lies outside Γ", exc,
                        cleared.desired_distance_m, self.action.target)  # fmt: skip
            self._navigator = TargetedNavigator(cleared, body_part=True)
            step = self._navigator.step(percepts.robot, target, centre)
        out.navigation, out.phase = step, step.phase
        if self._frozen is None and step.delta < self.freeze_within_m:
            self._frozen = (target, centre)
        if not step.done:
            out.velocity = step.command
            return
        out.velocity = STOP
        if self._arrived_s is None:
            self._arrived_s = now_s
        elif now_s - self._arrived_s >= 1.5 * self.step_period_s:  # the stop is in force
            out.events.append(Event("navigation_done"))
            self._navigator, self._command = None, STOP

    def _run_arm(self, now_s: float, percepts: Percepts, out: Outbox) -> None:
        arm = self._arm
        assert arm is not None
        p = self.arm_params
        if self.action.kind == "grasp" and percepts.holding.get(HAND) and not arm.closed_reported:
            arm.closed_reported = True
            out.events.append(Event("grasp_closed"))
        if arm.goal_id:
            waypoint = arm.waypoints[arm.index]
            if waypoint.stop_on_force and percepts.wrench_n.get(HAND, 0.0) > p.touch_force_n:
                hold = percepts.hand_point_in_chest()
                if hold is not None:
                    out.arm_goals.append(self._goal(tuple(hold), 0.3, now_s, arm))
                out.events.append(Event("touch"))
                self._arm = None
                return
            status = percepts.status(arm.goal_id, "right_arm")
            if status is None:
                if now_s - arm.sent_s > p.status_timeout_s:
                    out.events.append(Event("failure", "motion_timeout"))
                    self._arm = None
                return
            if status.state == "refused":
                reason = "out_of_reach" if "reach" in status.detail else "motion_failed"
                log.warning("arm goal %s refused: %s", arm.goal_id, status.detail)
                out.events.append(Event("failure", reason))
                self._arm = None
                return
            if status.state in ("failed", "cancelled"):
                out.events.append(Event("failure", "motion_failed"))
                self._arm = None
                return
            if status.state != "succeeded":
                if now_s - arm.sent_s > waypoint.duration_s + p.motion_slack_s:
                    out.events.append(Event("failure", "motion_timeout"))
                    self._arm = None
                return
            if waypoint.stop_on_force:  # reached the end without touching anything
                out.events.append(Event("failure", "out_of_reach"))
                self._arm = None
                return
            arm.index += 1
            arm.goal_id = ""
        if arm.index >= len(arm.waypoints):
            self._arm = None
            if self.action.kind == "grasp":
                if not percepts.holding.get(HAND):
                    out.events.append(Event("failure", "out_of_reach"))
            else:
                out.events.append(Event("motion_done"))
            return
        waypoint = arm.waypoints[arm.index]
        out.arm_goals.append(self._goal(waypoint.wrist_in_chest_m, waypoint.duration_s, now_s, arm))

    def _goal(self, wrist: tuple[float, ...], duration_s: float, now_s: float, arm: _Arm) -> ArmGoal:
        self._goal_counter += 1
        goal_id = f"{self.action.kind}-{self._goal_counter}"
        arm.goal_id, arm.sent_s = goal_id, now_s
        w = np.asarray(wrist, float)
        return ArmGoal(goal_id, (float(w[0]), float(w[1]), float(w[2])), duration_s)
