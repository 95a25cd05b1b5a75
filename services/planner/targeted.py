"""Targeted navigation (seed 001, section IV-A.2, eqs. 4-8): drive the robot to the desired pose M*
relative to a target, outside the comfort circle Γ when the target is a body part.

Phases (errors in the robot frame M, Fig. 3 of the paper):

1. ``pivot_to_target``: v = 0, ω = ω1(α) with α = atan2(ᴹY_M*, ᴹX_M*) (eq. 5);
2. ``walk``: v = v2(δ), δ = ‖ᴹP_M*‖, ω = ω1(α) (eq. 6); for a body part, once the robot is at Γ
   and the way to M* cuts it, ``follow_circle``: ω from eq. (7) (λ1, λ2) at the same v2, round Γ
   the shorter way towards M*, back to ``walk`` when the way no longer cuts Γ;
3. ``pivot_final``: v = 0, ω = ω1(β) with β the angle from X_M to X_M* (eq. 8); then ``arrived``.

with ω1(e) = sign(e)·ω_m if |e| > ω_m·dt else e/dt, v2(δ) = v_m if δ > v_m·dt else δ/dt, and dt the
walking-step period. Phases switch when the error falls below its threshold (τα, τδ, τβ; the paper
names them but gives no values: ours are parameters).

Beyond the paper (the iCub's Γ is small against its turning radius v_m/ω_m = 0.67 m, so "the same
linear velocity v2" would carry it into Γ while ω saturates): for a body part, the forward speed is
capped so that the robot's speed *towards* Γ's centre is at most ``barrier_rate_per_s`` times its
distance outside a circle ``barrier_margin_m`` inside Γ (a control-barrier condition,
ṙ ≥ −k (r − R + m), so r − R + m can only decay, never cross zero: the robot never comes closer
than R − m; the margin lets the follower settle on Γ itself instead of stalling at it); the error terms of eq. (7) keep their gain at v2 (its curvature term uses the capped speed), so
the robot turns towards Γ's tangent while it slows. On Γ itself the speed is capped at
``circle_speed_fraction · ω_m · R``: following a circle of radius R takes ω = v / R, and at the
iCub's R < v_m / ω_m the walk's ω_m cannot turn that fast at v_m. And a robot walking with
|α| > ``realign_threshold_rad`` (M* inside its turning circle: it would orbit M* for ever at v_m)
goes back to phase 1 and pivots to face M* again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from services.planner.circle_follow import circle_errors, circle_following_rate, segment_cuts_disc
from services.planner.commands import STOP, BaseCommand, VelocityLimits, clamp
from services.planner.geometry import Pose2D, wrap_angle
from services.planner.step_gate import STEP_PERIOD_S

Phase = Literal["pivot_to_target", "walk", "follow_circle", "pivot_final", "arrived"]
Side = Literal["left", "right", "front", "front_left", "front_right"]
_SIDE_BEARING_RAD = {
    "left": math.pi / 2,
    "right": -math.pi / 2,
    "front": 0.0,
    "front_left": math.pi / 4,
    "front_right": -math.pi / 4,
}
"""Bearing of M* from the target, relative to the direction the target faces [rad]."""


@dataclass(frozen=True)
class TargetedParams:
    """Parameters of targeted navigation; lengths [m], angles [rad], rates [1/s].

    ``comfort_radius_m`` R of Γ (centred on the target, or on the user: see :meth:`TargetedNavigator.step`);
    ``desired_distance_m`` the distance of M* from the target; ``side`` the target's side M* lies on,
    M* facing the target (the paper's HRP-2 stood at the user's ``left`` for the arm; the iCub
    grasps with its right hand and the simulated user's movable arm is the right one: ``right``
    for the forearm, ``front_right``, 45° off the user's forward, for the head, where the HMD's
    marker stays in view and the right hand reaches the mouth); ``lambda1``, ``lambda2`` the gains of
    eq. (7); ``step_period_s`` dt of eqs. (5), (6), (8); ``alpha_threshold_rad`` τα (phase 1 → 2),
    ``distance_threshold_m`` τδ (phase 2 → 3), ``beta_threshold_rad`` τβ (phase 3 → arrived);
    ``circle_activation_m`` how far outside Γ the robot starts following it; ``barrier_rate_per_s``
    k of the speed cap towards Γ and ``barrier_margin_m`` m, how far inside Γ that cap lets the robot
    go at most; ``replan_distance_m`` δ beyond which a robot in phase 3 (or
    arrived) starts again from phase 1 (the target moved); ``circle_speed_fraction`` of the
    fastest speed at which ω_m can follow Γ, the speed along Γ; ``realign_threshold_rad`` |α| beyond
    which a walking robot pivots again (phase 1); ``limits`` the velocity bounds.
    Defaults: the iCub's for the head (see docs/planner.md for how they were chosen): R = 0.60 m
    around the user's head, M* 0.60 m from the head at the user's front right;
    :data:`TARGET_PARAMS` has the forearm's.
    """

    comfort_radius_m: float = 0.60
    desired_distance_m: float = 0.60
    side: Side = "front_right"
    lambda1: float = 10.0
    lambda2: float = 5.0
    step_period_s: float = STEP_PERIOD_S
    alpha_threshold_rad: float = math.radians(2.0)
    distance_threshold_m: float = 0.01
    beta_threshold_rad: float = math.radians(0.5)
    circle_activation_m: float = 0.05
    barrier_rate_per_s: float = 1.0
    barrier_margin_m: float = 0.01
    replan_distance_m: float = 0.05
    circle_speed_fraction: float = 0.7
    realign_threshold_rad: float = math.radians(45.0)
    limits: VelocityLimits = field(default_factory=VelocityLimits)

    def __post_init__(self) -> None:
        if self.side not in _SIDE_BEARING_RAD:
            raise ValueError(f"side must be one of {list(_SIDE_BEARING_RAD)}, got {self.side!r}")
        positive = {
            "comfort_radius_m": self.comfort_radius_m,
            "desired_distance_m": self.desired_distance_m,
            "lambda1": self.lambda1,
            "lambda2": self.lambda2,
            "step_period_s": self.step_period_s,
            "alpha_threshold_rad": self.alpha_threshold_rad,
            "distance_threshold_m": self.distance_threshold_m,
            "beta_threshold_rad": self.beta_threshold_rad,
            "barrier_rate_per_s": self.barrier_rate_per_s,
            "replan_distance_m": self.replan_distance_m,
            "circle_speed_fraction": self.circle_speed_fraction,
            "realign_threshold_rad": self.realign_threshold_rad,
        }
        bad = {k: v for k, v in positive.items() if not (math.isfinite(v) and v > 0)}
        if bad:
            raise ValueError(f"targeted navigation parameters must be finite and > 0: {bad}")
        if self.circle_activation_m < 0 or not 0 <= self.barrier_margin_m < self.comfort_radius_m:
            raise ValueError(
                f"need circle_activation_m >= 0 and 0 <= barrier_margin_m < comfort_radius_m [m], got "
                f"{self.circle_activation_m}, {self.barrier_margin_m}"
            )


@dataclass(frozen=True)
class TargetedStep:
    """One control step: the ``command``, the ``phase`` it comes from, the paper's errors ``alpha``
    (bearing of M*), ``beta`` (heading error to M*'s) [rad] and ``delta`` (distance to M*) [m],
    ``done`` once arrived, and ``distance_to_target_m``, the robot's distance to Γ's centre [m]."""

    command: BaseCommand
    phase: Phase
    alpha: float
    beta: float
    delta: float
    done: bool
    distance_to_target_m: float


TARGET_PARAMS: dict[str, TargetedParams] = {
    "user_head": TargetedParams(),
    "user_forearm": TargetedParams(desired_distance_m=0.35, side="right"),
}
"""The iCub's parameters per body part (docs/planner.md). Γ is the same circle for both, R = 0.60 m
round the user's head: for the forearm, pass the head as ``comfort_centre`` (its M*, 0.35 m to the
right of the right forearm, lies 0.63 m from the head, outside Γ)."""


def params_for(target: str) -> TargetedParams:
    """The iCub's :class:`TargetedParams` for ``target`` (a key of :data:`TARGET_PARAMS`)."""
    if target not in TARGET_PARAMS:
        raise ValueError(f"no targeted-navigation parameters for {target!r}; known: {list(TARGET_PARAMS)}")
    return TARGET_PARAMS[target]


def desired_pose(target: Pose2D, params: TargetedParams) -> Pose2D:
    """M* (eq. 4's ᴼT*_M in the map frame): ``desired_distance_m`` from ``target`` on its ``side``,
    facing the target. ``target.theta`` is the direction the target faces (a seated user's forward)."""
    bearing = target.theta + _SIDE_BEARING_RAD[params.side]
    d = params.desired_distance_m
    return Pose2D(target.x + d * math.cos(bearing), target.y + d * math.sin(bearing), wrap_angle(bearing + math.pi))


def pivot_rate(error_rad: float, max_rate_rps: float, period_s: float) -> float:
    """ω1 of eqs. (5) and (8): saturated at ω_m, dead-beat (error / dt) within one step of it."""
    if abs(error_rad) > max_rate_rps * period_s:
        return math.copysign(max_rate_rps, error_rad)
    return error_rad / period_s


def walk_speed(distance_m: float, max_speed_mps: float, period_s: float) -> float:
    """v2 of eq. (6): v_m, dead-beat (δ / dt) within one step of M*."""
    return max_speed_mps if distance_m > max_speed_mps * period_s else distance_m / period_s


class TargetedNavigator:
    """The three-phase controller; ``body_part`` enables Γ (comfort circle) around the target.

    :meth:`step` is pure but for the phase and the circle direction it remembers; call it each
    control tick with the robot's and the target's poses in the map frame (the target may come
    from vision's map memory, out of view). The command is always within ``params.limits``.
    """

    def __init__(self, params: TargetedParams | None = None, body_part: bool = True) -> None:
        self.params = params or TargetedParams()
        self.body_part = body_part
        self.phase: Phase = "pivot_to_target"
        self._circle_direction = 0

    def reset(self) -> None:
        """Start again from phase 1 (a new target)."""
        self.phase, self._circle_direction = "pivot_to_target", 0

    def step(self, robot: Pose2D, target: Pose2D, comfort_centre: Pose2D | None = None) -> TargetedStep:
        """The command for ``robot`` to reach M* of ``target`` (map frame); Γ is centred on
        ``comfort_centre`` (the user, when the target is one of their limbs) or, by default, on
        ``target`` itself."""
        p, lim = self.params, self.params.limits
        goal = desired_pose(target, p)
        centre = target if comfort_centre is None else comfort_centre
        if self.body_part and goal.distance_to(centre) < p.comfort_radius_m - 1e-9:
            raise ValueError(
                f"M* lies inside Γ: {goal.distance_to(centre):.3f} m from Γ's centre, R = {p.comfort_radius_m} m"
            )
        rel = goal.relative_to(robot)
        alpha, delta, beta = math.atan2(rel.y, rel.x), math.hypot(rel.x, rel.y), rel.theta
        to_target = robot.distance_to(centre)
        self._update_phase(robot, centre, goal, alpha, delta, beta, to_target)
        w_alpha = pivot_rate(alpha, lim.max_angular_rps, p.step_period_s)
        if self.phase == "pivot_to_target":
            cmd = BaseCommand(0.0, w_alpha)
        elif self.phase == "walk":
            cmd = BaseCommand(walk_speed(delta, lim.max_linear_mps, p.step_period_s), w_alpha)
        elif self.phase == "follow_circle":
            v2 = min(
                walk_speed(delta, lim.max_linear_mps, p.step_period_s),
                p.circle_speed_fraction * lim.max_angular_rps * p.comfort_radius_m,
            )
            errors = circle_errors(robot, centre.x, centre.y, p.comfort_radius_m, self._circle_direction)
            v = self._barrier_speed(robot, centre, v2, to_target)
            cmd = BaseCommand(v, circle_following_rate(errors, v2, p.lambda1, p.lambda2, feedforward_v_mps=v))
        elif self.phase == "pivot_final":
            cmd = BaseCommand(0.0, pivot_rate(beta, lim.max_angular_rps, p.step_period_s))
        else:
            cmd = STOP
        if self.body_part and cmd.v_mps > 0:
            cmd = BaseCommand(self._barrier_speed(robot, centre, cmd.v_mps, to_target), cmd.w_rps)
        return TargetedStep(clamp(cmd, lim), self.phase, alpha, beta, delta, self.phase == "arrived", to_target)

    def _update_phase(
        self, robot: Pose2D, target: Pose2D, goal: Pose2D, alpha: float, delta: float, beta: float, to_target: float
    ) -> None:
        p = self.params
        if self.phase in ("pivot_final", "arrived") and delta > p.replan_distance_m:
            self.phase = "pivot_to_target"
        if self.phase == "pivot_to_target":
            if delta < p.distance_threshold_m:
                self.phase = "pivot_final"
            elif abs(alpha) < p.alpha_threshold_rad:
                self.phase = "walk"
        if self.phase in ("walk", "follow_circle") and delta < p.distance_threshold_m:
            self.phase = "pivot_final"
        if self.phase == "walk" and abs(alpha) > p.realign_threshold_rad:
            self.phase = "pivot_to_target"
        if self.phase == "walk" and self.body_part and self._must_follow(robot, target, goal, to_target):
            self.phase = "follow_circle"
            self._circle_direction = self._shorter_way_round(robot, target, goal)
        elif self.phase == "follow_circle" and not self._heads_inward(robot, target, goal):
            self.phase = "walk"
        if self.phase == "pivot_final" and abs(beta) < p.beta_threshold_rad:
            self.phase = "arrived"

    def _must_follow(self, robot: Pose2D, target: Pose2D, goal: Pose2D, to_target: float) -> bool:
        """At Γ (within the activation distance) with the way to M* going into Γ: it cuts Γ, or the
        robot, let a little inside Γ by the speed cap, would have to go further in."""
        radius = self.params.comfort_radius_m
        if to_target > radius + self.params.circle_activation_m or not self._heads_inward(robot, target, goal):
            return False
        return to_target < radius or segment_cuts_disc(robot.x, robot.y, goal.x, goal.y, target.x, target.y, radius)

    @staticmethod
    def _heads_inward(robot: Pose2D, target: Pose2D, goal: Pose2D) -> bool:
        """Whether the straight way from the robot to M* starts towards Γ's centre. Leaving Γ when it
        no longer does (the tangent towards M*) keeps a robot the speed cap let a little inside Γ
        from following Γ round past an M* outside it."""
        return (goal.x - robot.x) * (robot.x - target.x) + (goal.y - robot.y) * (robot.y - target.y) < 0.0

    @staticmethod
    def _shorter_way_round(robot: Pose2D, target: Pose2D, goal: Pose2D) -> int:
        """+1 (counter-clockwise) or −1: the way round Γ's centre from the robot to M* that is shorter."""
        here = math.atan2(robot.y - target.y, robot.x - target.x)
        there = math.atan2(goal.y - target.y, goal.x - target.x)
        return 1 if wrap_angle(there - here) >= 0 else -1

    def _barrier_speed(self, robot: Pose2D, target: Pose2D, v_mps: float, to_target: float) -> float:
        if to_target <= 0:
            return 0.0
        inward = (
            (target.x - robot.x) * math.cos(robot.theta) + (target.y - robot.y) * math.sin(robot.theta)
        ) / to_target
        if inward <= 0:
            return v_mps
        outside_m = max(to_target - self.params.comfort_radius_m + self.params.barrier_margin_m, 0.0)
        return min(v_mps, self.params.barrier_rate_per_s * outside_m / inward)
