"""One limb's controller, without the bus: goals in, a command and status messages out, every tick.

:class:`LimbController` is what ``services/limbs/main.py`` runs at 200 Hz of sim time. Per goal it
takes the whole plan from :class:`~services.limbs.plans.MotionPlanner` once, turns the limb's
reference into servo-lag-compensated commands (:mod:`services.limbs.servo_lead`) and then only
looks them up. Its states:

- **idle**: holds the posture it last commanded (or, at start, the measured one);
- **accepted** (goal checked, start in the future): blends by minimum jerk from the posture at
  acceptance to the plan's first sample, arriving at the start time;
- **running**: the plan, sample ``round((now − start) / period)``; after its end, the last sample
  held and the goal ``succeeded``;
- a new valid goal **pre-empts** the current one (``cancelled``, naming the new goal); a refused
  goal (:func:`~services.limbs.goals.check_goal`, or a target out of reach) leaves the current one
  running and the posture held;
- **lost joint states** (none newer than ``state_timeout_s``): the running goal ``failed``, the
  posture held (the last command repeated) with a ``holding`` status saying why, and a second
  ``holding`` status when the states are back; then it takes goals again.

Every plan's reference passes the limb's joint velocity and acceleration limits
(:mod:`services.limbs.rate_limits`), the same for both styles, before the compensation; the
commands then pass a looser safety clamp. The eyes are computed each tick from the gaze point and the *measured* torso and neck
(:mod:`services.limbs.vor`), which is the vestibulo-ocular counter-rotation.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from schemas.planner import MotionGoal
from services.limbs.goals import CheckedGoal, GoalRefused, check_goal
from services.limbs.plans import ActionPlan, MotionPlanner
from services.limbs.rate_limits import COMMAND_LIMIT_FACTOR, RATE_LIMITS, JointRateLimits, RateLimiter, limit_path
from services.limbs.servo_lead import lead_compensated, servo_inertia_terms_s2, servo_time_constants_s
from services.limbs.vor import eye_angles_towards
from services.motion.minimum_jerk import minimum_jerk_progress
from sim.joints import HOME_POSTURE, LIMB_JOINTS

LIMBS = ("eyes", "head", "torso", "right_arm")
REACH_TOLERANCE_M = 0.01
"""A wrist goal the arm and torso cannot bring the wrist within this distance of is refused [m]."""


@dataclass(frozen=True)
class StatusUpdate:
    """What goes out on ``motion/status/{limb}``."""

    goal_id: str
    state: str
    progress: float = 0.0
    detail: str = ""


@dataclass
class _Active:
    goal: CheckedGoal
    plan: ActionPlan
    commands: np.ndarray  # (n, k) [rad], joints only (the eyes compute theirs each tick)
    blend_from: np.ndarray | None
    accepted_ns: int
    running: bool = False
    last_progress_report: float = field(default=-1.0)


class LimbController:
    """Parameters: ``limb`` (one of :data:`LIMBS`), the shared ``planner``, ``period_s`` [s],
    ``delay_s`` (command-to-servo delay the lead compensates [s]) and ``state_timeout_s`` [s]."""

    def __init__(
        self,
        limb: str,
        planner: MotionPlanner,
        period_s: float = 0.005,
        delay_s: float = 0.005,
        state_timeout_s: float = 0.05,
    ) -> None:
        if limb not in LIMBS:
            raise ValueError(f"limb {limb!r} is not one of {list(LIMBS)}")
        self.limb = limb
        self.planner = planner
        self.period_s = period_s
        self.delay_s = delay_s
        self.state_timeout_s = state_timeout_s
        self.joints = LIMB_JOINTS[limb]  # type: ignore[index]
        self.time_constants_s = servo_time_constants_s(self.joints)
        planner.kinematics.reset()
        self.inertia_terms_s2 = servo_inertia_terms_s2(planner.kinematics.model, planner.kinematics.data, self.joints)
        planner.kinematics.reset()
        self.limits = RATE_LIMITS[limb]  # type: ignore[index]
        self.limiter = RateLimiter(
            JointRateLimits(
                self.limits.velocity_radps * COMMAND_LIMIT_FACTOR,
                self.limits.acceleration_radps2 * COMMAND_LIMIT_FACTOR,
            ),
            period_s,
        )
        self.active: _Active | None = None
        self.holding_since_ns: int | None = None
        self.last_goal_id = ""
        self._pending: list[StatusUpdate] = []

    # -- goals ------------------------------------------------------------------------------------
    def on_goal(self, goal: MotionGoal, now_ns: int) -> list[StatusUpdate]:
        """Check a goal and start it (pre-empting a running one) or refuse it."""
        out: list[StatusUpdate] = []
        try:
            if self.holding_since_ns is not None:
                raise GoalRefused("holding: no recent sim/joint_states, so no goal can start until they are back")
            checked = check_goal(goal, self.limb, now_ns)
            if checked.wrist_goal_m is not None:
                if checked.style != "minimum_jerk":
                    raise GoalRefused(
                        "a wrist point (pose) is a goal for style 'minimum_jerk' only: the human-like "
                        "controller follows the model's path to the action's own goal"
                    )
                error = self.planner.reach_error_m(np.asarray(checked.wrist_goal_m))
                if error > REACH_TOLERANCE_M:
                    raise GoalRefused(
                        f"target {np.round(checked.wrist_goal_m, 3).tolist()} m (chest frame) is out of reach: "
                        f"arm and torso together stay {100 * error:.1f} cm from it (tolerance "
                        f"{100 * REACH_TOLERANCE_M:.0f} cm)"
                    )
            try:
                plan = self.planner.plan(
                    checked.action,
                    checked.style,
                    checked.seed,
                    checked.wrist_goal_m,
                    self.limb,
                    checked.seat_bearing_rad,
                )
            except ValueError as exc:  # a seat off the arc, no conditioned model
                raise GoalRefused(str(exc)) from None
        except GoalRefused as exc:
            running = (
                f"; goal {self.active.goal.goal_id!r} continues" if self.active is not None else "; holding posture"
            )
            return [StatusUpdate(goal.goal_id, "refused", 0.0, f"{exc}{running}")]
        if self.active is not None:
            out.append(
                StatusUpdate(
                    self.active.goal.goal_id,
                    "cancelled",
                    self._progress(now_ns),
                    f"pre-empted by goal {goal.goal_id!r}",
                )
            )
        current = self.limiter.position
        commands = (
            lead_compensated(
                limit_path(plan.joints_rad[self.limb], self.limits, self.period_s),
                self.period_s,
                self.time_constants_s,
                self.delay_s,
                self.inertia_terms_s2,
            )
            if self.limb != "eyes"
            else np.zeros((plan.n_samples, 0))
        )
        self.active = _Active(checked, plan, commands, current, now_ns)
        self.last_goal_id = goal.goal_id
        detail = (
            f"{checked.action.key} {checked.style} from {checked.start_ns * 1e-9:.3f} s for {plan.duration_s:.2f} s"
        )
        if self.limb == "right_arm" and plan.ik_error_m[-1] > REACH_TOLERANCE_M:
            detail += f"; the wrist ends {100 * plan.ik_error_m[-1]:.1f} cm short of the goal (the arm cannot reach it with this torso)"
        if plan.clipped:
            detail += f"; clipped to joint limits: {', '.join(plan.clipped)}"
        out.append(StatusUpdate(goal.goal_id, "accepted", 0.0, detail))
        return out

    def _progress(self, now_ns: int) -> float:
        if self.active is None:
            return 0.0
        elapsed = (now_ns - self.active.goal.start_ns) * 1e-9
        return float(np.clip(elapsed / max(self.active.plan.duration_s, 1e-9), 0.0, 1.0))

    # -- the tick ---------------------------------------------------------------------------------
    def step(
        self, now_ns: int, measured: dict[str, float] | None, measured_stamp_ns: int | None,
        measured_velocity: dict[str, float] | None = None,
    ) -> tuple[np.ndarray | None, list[StatusUpdate]]:  # fmt: skip
        """The command (k,) [rad] for this tick (``None``: nothing to send yet) and status updates."""
        out, self._pending = self._pending, []
        fresh = (
            measured is not None
            and measured_stamp_ns is not None
            and ((now_ns - measured_stamp_ns) * 1e-9 <= self.state_timeout_s)
        )
        if not fresh:
            return self._hold(now_ns, measured_stamp_ns, out)
        assert measured is not None
        if self.holding_since_ns is not None:
            lost = (now_ns - self.holding_since_ns) * 1e-9
            out.append(
                StatusUpdate(
                    self.last_goal_id,
                    "holding",
                    0.0,
                    f"sim/joint_states are back after {lost:.3f} s: holding posture, ready for goals",
                )
            )
            self.holding_since_ns = None
        if self.limiter.position is None:
            self.limiter.reset(self._measured_posture(measured))
        target = self._target(now_ns, measured, measured_velocity or {}, out)
        return self.limiter.step(target), out

    def _hold(
        self, now_ns: int, stamp_ns: int | None, out: list[StatusUpdate]
    ) -> tuple[np.ndarray | None, list[StatusUpdate]]:
        if self.holding_since_ns is None and self.limiter.position is not None:
            self.holding_since_ns = now_ns
            age = "never received" if stamp_ns is None else f"none for {(now_ns - stamp_ns) * 1e-9:.3f} s"
            if self.active is not None:
                out.append(
                    StatusUpdate(
                        self.active.goal.goal_id,
                        "failed",
                        self._progress(now_ns),
                        f"lost sim/joint_states ({age}): goal abandoned",
                    )
                )
                self.active = None
            out.append(
                StatusUpdate(self.last_goal_id, "holding", 0.0, f"sim/joint_states {age}: holding the last command")
            )
        return self.limiter.position, out

    def _measured_posture(self, measured: dict[str, float]) -> np.ndarray:
        return np.array([measured.get(j, HOME_POSTURE.get(j, 0.0)) for j in self.joints])

    def _target(
        self, now_ns: int, measured: dict[str, float], velocity: dict[str, float], out: list[StatusUpdate]
    ) -> np.ndarray:
        held = self.limiter.position
        assert held is not None
        a = self.active
        if a is None:
            return held
        plan, start = a.plan, a.goal.start_ns
        if now_ns < start:  # blend into the plan's first sample, arriving at the start time
            if self.limb == "eyes":
                return self._eyes(plan.gaze_points_m[0], measured, velocity)
            if a.blend_from is None:
                a.blend_from = held
            span = max(start - a.accepted_ns, 1)
            s, _, _ = minimum_jerk_progress(np.array([(now_ns - a.accepted_ns) / span]), 1.0)
            return a.blend_from + float(s[0]) * (a.commands[0] - a.blend_from)
        index = round((now_ns - start) * 1e-9 / self.period_s)
        progress = self._progress(now_ns)
        if not a.running:
            a.running = True
            out.append(StatusUpdate(a.goal.goal_id, "running", progress, f"started at {now_ns * 1e-9:.3f} s"))
        if index >= plan.n_samples - 1:
            out.append(StatusUpdate(a.goal.goal_id, "succeeded", 1.0, f"ended at {now_ns * 1e-9:.3f} s"))
            self.active = None
            index = plan.n_samples - 1
        elif progress - a.last_progress_report >= 0.25:
            a.last_progress_report = progress
            out.append(StatusUpdate(a.goal.goal_id, "running", progress))
        if self.limb == "eyes":
            return self._eyes_led(plan.gaze_points_m, index, measured, velocity)
        return a.commands[index]

    def _eyes(
        self, point_m: np.ndarray, measured: dict[str, float], velocity: dict[str, float], ahead_s: float = 0.0
    ) -> np.ndarray:
        """Eye angles towards ``point_m`` with torso and neck where they will be ``ahead_s`` from the
        measurement (at their measured velocity)."""
        kin = self.planner.kinematics
        names = LIMB_JOINTS["torso"] + LIMB_JOINTS["head"]
        head = {n: measured.get(n, 0.0) + ahead_s * velocity.get(n, 0.0) for n in names}
        kin.set_joints(head | {j: 0.0 for j in self.joints})
        origin, rotation = kin.eyes_frame_chest()
        return eye_angles_towards(point_m, origin, rotation)

    def _eyes_led(
        self, points_m: np.ndarray, index: int, measured: dict[str, float], velocity: dict[str, float]
    ) -> np.ndarray:
        """The eyes' command: the VOR angles at ``delay_s`` ahead, with the servo's lag and inertia
        inverted on the angles' own velocity and acceleration (central differences over ±1 tick)."""
        dt, lead = self.period_s, self.delay_s
        last = len(points_m) - 1
        angles = [
            self._eyes(points_m[min(max(index + round(lead / dt) + k, 0), last)], measured, velocity, lead + k * dt)
            for k in (-1, 0, 1)
        ]
        rate = (angles[2] - angles[0]) / (2 * dt)
        acceleration = (angles[2] - 2 * angles[1] + angles[0]) / dt**2
        return angles[1] + self.time_constants_s * rate + self.inertia_terms_s2 * acceleration
