"""One limb's controller, without the bus: goals in, a command and status messages out, every tick.

:class:`LimbController` is what ``services/limbs/main.py`` runs at 200 Hz of sim time. Per goal it
takes the whole plan from :class:`~services.limbs.plans.MotionPlanner` once, turns the limb's
reference into servo-lag-compensated commands (:mod:`services.limbs.servo_lead`) and then only
looks them up. Its states:

- **idle**: holds the posture it last commanded (or, at start, the measured one);
- **accepted** (goal checked, start in the future): a lead-in from the posture at acceptance to
  the plan's first sample, arriving at the start time with the plan's velocity and acceleration
  (:mod:`services.limbs.preroll`);
- **running**: the plan, sample ``round((now − start) / period)``; at its end the goal
  ``succeeded``, then the lead-out to rest (:func:`~services.limbs.preroll.lead_out`) and the
  last sample held;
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

from concurrent.futures import Future
from dataclasses import dataclass, field

import numpy as np

from schemas.planner import MotionGoal
from services.limbs.eye_commands import eyes_led, eyes_towards
from services.limbs.goal_preparation import REACH_TOLERANCE_M, PreparedGoal, prepare_goal
from services.limbs.goals import CheckedGoal, GoalRefused, check_goal
from services.limbs.look import LookHold, take_look_goal
from services.limbs.plan_process import LimbPlanning, PlanProcess
from services.limbs.plans import ActionPlan, MotionPlanner
from services.limbs.preroll import settled_lead_in
from services.limbs.rate_limits import (
    COMMAND_LIMIT_FACTOR,
    RATE_LIMITS,
    JointRateLimits,
    RateLimiter,
    limit_path,
    within_rate_limits,
)
from services.limbs.servo_lead import lead_compensated, servo_inertia_terms_s2, servo_time_constants_s
from services.limbs.status import StatusUpdate
from services.limbs.take_up import PLAN_ALLOWANCE_S, TAKE_UP_LEAD_S, take_up_ns
from sim.joints import HOME_POSTURE, LIMB_JOINTS

LIMBS = ("eyes", "head", "torso", "right_arm")


@dataclass
class _Pending:
    goal: CheckedGoal
    outcome: Future[PreparedGoal | GoalRefused]
    due_ns: int


@dataclass
class _Active:
    goal: CheckedGoal
    plan: ActionPlan
    commands: np.ndarray  # (n, k) [rad], joints only (the eyes compute theirs each tick)
    reference: np.ndarray  # (n, k) [rad], the rate-limited reference the commands compensate
    accepted_ns: int
    lead_in: np.ndarray | None = None  # (m, k) [rad] commands from lead_in_from_ns to the start
    lead_in_from_ns: int = 0
    running: bool = False
    last_progress_report: float = field(default=-1.0)


class LimbController:
    """Parameters: ``limb`` (one of :data:`LIMBS`), the shared ``planner``, ``period_s`` [s],
    ``delay_s`` (command-to-servo delay the lead compensates [s]) and ``state_timeout_s`` [s];
    ``background``: plans in a child process (``plan_process`` if given, already spawned: then the
    caller waits for it with :meth:`wait_ready`; else one spawned and waited for here)."""

    def __init__(
        self,
        limb: str,
        planner: MotionPlanner,
        period_s: float = 0.005,
        delay_s: float = 0.005,
        state_timeout_s: float = 0.05,
        background: bool = False,
        plan_allowance_s: float = PLAN_ALLOWANCE_S,
        take_up_lead_s: float = TAKE_UP_LEAD_S,
        plan_process: PlanProcess | None = None,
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
        kin = planner.kinematics
        self.inertia_terms_s2 = servo_inertia_terms_s2(kin.model, kin.data, self.joints)
        kin.reset()
        self.kinematics = planner.kinematics.fork()
        """The tick's own kinematics (the eyes' VOR): the planner's may be busy in the worker."""
        self.limits = RATE_LIMITS[limb]  # type: ignore[index]
        self.limiter = RateLimiter(
            JointRateLimits(
                self.limits.velocity_radps * COMMAND_LIMIT_FACTOR,
                self.limits.acceleration_radps2 * COMMAND_LIMIT_FACTOR,
            ),
            period_s,
        )
        self.active: _Active | None = None
        self.pending: _Pending | None = None
        self._coast: np.ndarray | None = None  # (m, k) [rad]: the ended goal's lead-out commands
        self._coast_from_ns = 0
        self.plan_allowance_ns = round(plan_allowance_s * 1e9)
        self.take_up_lead_ns = round(take_up_lead_s * 1e9)
        self.plans_late = 0
        """Plans not ready at their due tick (the tick waited for them)."""
        self._worker = (plan_process or PlanProcess()) if background else None
        """The background mode's plans: a child process, so they never hold the tick's GIL."""
        if self._worker is not None:
            self._worker.configure(self._planning())
            if plan_process is None:
                self._worker.wait_ready()
        self.holding_since_ns: int | None = None
        self.last_goal_id = ""
        self._pending: list[StatusUpdate] = []
        self.look = LookHold(limb, self.kinematics, period_s)

    # -- goals ------------------------------------------------------------------------------------
    def on_goal(self, goal: MotionGoal, now_ns: int) -> list[StatusUpdate]:
        """Check a goal and start it (pre-empting a running one) or refuse it; in the background
        mode only the quick checks happen here and the rest at the goal's due tick (:meth:`step`)."""
        if goal.action == "look":
            return take_look_goal(self, goal, now_ns)
        try:
            if self.holding_since_ns is not None:
                raise GoalRefused("holding: no recent sim/joint_states, so no goal can start until they are back")
            checked = check_goal(goal, self.limb, now_ns)
            if checked.wrist_goal_m is not None and checked.style != "minimum_jerk":
                raise GoalRefused(
                    "a wrist point (pose) is a goal for style 'minimum_jerk' only: the human-like "
                    "controller follows the model's path to the action's own goal"
                )
        except GoalRefused as exc:
            return [self._refused(goal.goal_id, exc)]
        if self._worker is None:
            return self._take_up(checked, self._prepare(checked), now_ns)
        out = []
        if self.pending is not None:
            out.append(
                StatusUpdate(
                    self.pending.goal.goal_id,
                    "cancelled",
                    0.0,
                    f"superseded by goal {goal.goal_id!r} before it started",
                )
            )
        due = take_up_ns(checked.start_ns, now_ns, self.plan_allowance_ns, self.take_up_lead_ns)
        self.pending = _Pending(checked, self._worker.submit(checked), due)
        return out

    def wait_ready(self) -> None:
        """Block until the planning process is ready (background mode; at once otherwise)."""
        if self._worker is not None:
            self._worker.wait_ready()

    def close(self) -> None:
        """Stop the planning process (a plan under way is abandoned)."""
        if self._worker is not None:
            self._worker.close()

    def _planning(self) -> LimbPlanning:
        p = self.planner
        return LimbPlanning(
            p.human_model, p.conditioned, self.limb, self.limits, p.period_s, self.period_s, self.delay_s,
            self.time_constants_s, self.inertia_terms_s2,
        )  # fmt: skip

    def _refused(self, goal_id: str, exc: GoalRefused) -> StatusUpdate:
        running = f"; goal {self.active.goal.goal_id!r} continues" if self.active is not None else "; holding posture"
        return StatusUpdate(goal_id, "refused", 0.0, f"{exc}{running}")

    def _prepare(self, checked: CheckedGoal) -> PreparedGoal | GoalRefused:
        return prepare_goal(
            checked, self.planner, self.limb, self.limits, self.period_s, self.delay_s,
            self.time_constants_s, self.inertia_terms_s2,
        )  # fmt: skip

    def _take_up(self, checked: CheckedGoal, prepared: PreparedGoal | GoalRefused, now_ns: int) -> list[StatusUpdate]:
        if isinstance(prepared, GoalRefused):
            return [self._refused(checked.goal_id, prepared)]
        out: list[StatusUpdate] = []
        if self.active is not None:
            out.append(
                StatusUpdate(
                    self.active.goal.goal_id,
                    "cancelled",
                    self._progress(now_ns),
                    f"pre-empted by goal {checked.goal_id!r}",
                )
            )
        plan = prepared.plan
        self._coast = None
        self.look.release()
        self.active = _Active(checked, plan, prepared.commands, prepared.reference, now_ns)
        self.last_goal_id = checked.goal_id
        detail = (
            f"{checked.action.key} {checked.style} from {checked.start_ns * 1e-9:.3f} s for {plan.duration_s:.2f} s"
        )
        if self.limb == "right_arm" and plan.ik_error_m[-1] > REACH_TOLERANCE_M:
            detail += f"; the wrist ends {100 * plan.ik_error_m[-1]:.1f} cm short of the goal (the arm cannot reach it with this torso)"
        if plan.clipped:
            detail += f"; clipped to joint limits: {', '.join(plan.clipped)}"
        out.append(StatusUpdate(checked.goal_id, "accepted", 0.0, detail))
        return out

    def _take_up_due(self, now_ns: int) -> list[StatusUpdate]:
        """The pending goal's plan, at its due tick (waiting for the worker if it is not ready)."""
        pending = self.pending
        if pending is None or now_ns < pending.due_ns:
            return []
        self.pending = None
        if not pending.outcome.done():
            self.plans_late += 1
        return self._take_up(pending.goal, pending.outcome.result(), now_ns)

    def _start_lead_in(self, a: _Active, held: np.ndarray, now_ns: int) -> None:
        """The commands from ``now_ns`` to the start: a lead-in in the reference from ``held``
        (:mod:`services.limbs.preroll`), compensated together with the plan, whose commands are
        replaced by the joint compensation's (continuous across the start)."""
        n = max(round((a.goal.start_ns - now_ns) * 1e-9 / self.period_s), 1)
        if self.limb == "eyes" or len(a.reference) < 4:
            a.lead_in, a.lead_in_from_ns = np.repeat(held[None, :], n, axis=0), now_ns
            return
        path = np.vstack([settled_lead_in(held, a.reference, n, self.period_s), a.reference])
        if not within_rate_limits(path, self.limits, self.period_s):  # the sample-by-sample limiter is slow
            path = limit_path(path, self.limits, self.period_s)
        commands = lead_compensated(
            path, self.period_s, self.time_constants_s, self.delay_s, self.inertia_terms_s2
        )  # fmt: skip
        a.lead_in, a.commands, a.lead_in_from_ns = commands[:n], commands[n:], now_ns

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
        out += self._take_up_due(now_ns)
        target = self._target(now_ns, measured, measured_velocity or {}, out)
        return self.limiter.step(target), out

    def _hold(
        self, now_ns: int, stamp_ns: int | None, out: list[StatusUpdate]
    ) -> tuple[np.ndarray | None, list[StatusUpdate]]:
        if self.holding_since_ns is None and self.limiter.position is not None:
            self.holding_since_ns = now_ns
            self._coast = None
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
            if self.pending is not None:
                out.append(
                    StatusUpdate(
                        self.pending.goal.goal_id, "failed", 0.0, f"lost sim/joint_states ({age}) before it started"
                    )
                )
                self.pending = None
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
        if self.look.active:
            return self.look.command(held, measured, velocity, out)
        a = self.active
        if a is None:  # after a goal's end: its lead-out, then the last command held
            if self._coast is None or len(self._coast) == 0:
                return held
            k = round((now_ns - self._coast_from_ns) * 1e-9 / self.period_s) - 1
            return self._coast[min(max(k, 0), len(self._coast) - 1)]
        plan, start = a.plan, a.goal.start_ns
        if now_ns < start:  # blend into the plan's first sample, arriving at the start time
            if self.limb == "eyes":
                return eyes_towards(self.kinematics, plan.gaze_points_m[0], measured, velocity)
            if a.lead_in is None:
                self._start_lead_in(a, held, now_ns)
            assert a.lead_in is not None
            k = round((now_ns - a.lead_in_from_ns) * 1e-9 / self.period_s)
            return a.lead_in[min(max(k, 0), len(a.lead_in) - 1)]
        index = round((now_ns - start) * 1e-9 / self.period_s)
        progress = self._progress(now_ns)
        if not a.running:
            a.running = True
            out.append(StatusUpdate(a.goal.goal_id, "running", progress, f"started at {now_ns * 1e-9:.3f} s"))
        if index >= plan.n_samples - 1:
            out.append(StatusUpdate(a.goal.goal_id, "succeeded", 1.0, f"ended at {now_ns * 1e-9:.3f} s"))
            self.active = None
            index = plan.n_samples - 1
            self._coast, self._coast_from_ns = a.commands[plan.n_samples :], now_ns
        elif progress - a.last_progress_report >= 0.25:
            a.last_progress_report = progress
            out.append(StatusUpdate(a.goal.goal_id, "running", progress))
        if self.limb == "eyes":
            return eyes_led(
                self.kinematics, plan.gaze_points_m, index, measured, velocity, self.period_s, self.delay_s,
                self.time_constants_s, self.inertia_terms_s2,
            )  # fmt: skip
        return a.commands[index]
