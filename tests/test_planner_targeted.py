"""Targeted navigation (seed 001, eqs. 4-8) on an exactly integrated unicycle: the phases converge,
the circle follower holds Γ, the bounds always hold, the robot stays out of Γ and ends at M*."""

from __future__ import annotations

import math

import numpy as np
import pytest

from services.planner.circle_follow import circle_errors, circle_following_rate
from services.planner.commands import BaseCommand, VelocityLimits, clamp
from services.planner.geometry import Pose2D, wrap_angle
from services.planner.targeted import TargetedNavigator, TargetedParams, desired_pose, params_for
from tests.planner_unicycle import advance, simulate

PARAMS = TargetedParams()
USER = Pose2D(1.0, -0.5, 0.4)
LIMITS = VelocityLimits()


def _navigate(start: Pose2D, target: Pose2D, params: TargetedParams, body_part: bool, dt_s: float, max_s: float):
    nav = TargetedNavigator(params, body_part=body_part)

    def control(pose: Pose2D):
        step = nav.step(pose, target)
        return step.command, step, step.done

    return simulate(start, control, dt_s, max_s)


@pytest.mark.parametrize(("side", "sign"), [("left", 1.0), ("right", -1.0)])
def test_m_star_is_on_the_users_side_facing_the_user(side: str, sign: float) -> None:
    params = TargetedParams(side=side)  # type: ignore[arg-type]
    for heading in np.linspace(-math.pi, math.pi, 13):
        user = Pose2D(0.3, 0.2, float(heading))
        m = desired_pose(user, params)
        assert m.distance_to(user) == pytest.approx(params.desired_distance_m)
        in_user = m.relative_to(user)
        assert in_user.x == pytest.approx(0.0, abs=1e-12) and sign * in_user.y > 0
        user_in_robot = user.relative_to(m)
        assert user_in_robot.x == pytest.approx(params.desired_distance_m) and abs(user_in_robot.y) < 1e-12
    front = desired_pose(Pose2D(0, 0, 0), TargetedParams(side="front"))
    assert (front.x, front.y) == pytest.approx((PARAMS.desired_distance_m, 0.0))
    assert abs(wrap_angle(front.theta - math.pi)) < 1e-12
    diagonal = desired_pose(Pose2D(0, 0, 0), TargetedParams(side="front_right", desired_distance_m=1.0))
    assert (diagonal.x, diagonal.y) == pytest.approx((math.sqrt(0.5), -math.sqrt(0.5)))
    assert diagonal.theta == pytest.approx(math.radians(135.0))


@pytest.mark.parametrize("start_deg", range(0, 360, 15))
def test_phase_1_pivots_in_place_until_alpha_is_below_its_threshold(start_deg: int) -> None:
    start = Pose2D(3.0, 1.0, math.radians(start_deg))
    nav = TargetedNavigator(PARAMS, body_part=True)
    pose, t = start, 0.0
    step = nav.step(pose, USER)
    while step.phase == "pivot_to_target":
        assert step.command.v_mps == 0.0 and abs(step.command.w_rps) <= LIMITS.max_angular_rps
        pose, t = advance(pose, step.command, 0.05), t + 0.05
        assert t <= math.pi / LIMITS.max_angular_rps + 3.0, "phase 1 did not converge"
        step = nav.step(pose, USER)
    assert step.phase == "walk"
    assert abs(step.alpha) < PARAMS.alpha_threshold_rad
    assert (pose.x, pose.y) == (start.x, start.y)


@pytest.mark.parametrize("start_deg", range(0, 360, 15))
def test_phase_3_pivots_at_m_star_until_beta_is_below_its_threshold(start_deg: int) -> None:
    goal = desired_pose(USER, PARAMS)
    start = Pose2D(goal.x, goal.y, goal.theta + math.radians(start_deg))
    run = _navigate(start, USER, PARAMS, True, 0.05, math.pi / LIMITS.max_angular_rps + 3.0)
    last = run.records[-1]
    assert last.done and last.phase == "arrived"
    assert {r.phase for r in run.records} <= {"pivot_final", "arrived"}
    assert all(c.v_mps == 0.0 for c in run.commands)
    end = run.poses[-1]
    assert (end.x, end.y) == (goal.x, goal.y)
    assert abs(wrap_angle(end.theta - goal.theta)) < PARAMS.beta_threshold_rad


def _follow_circle(start: Pose2D, radius_m: float, direction: int, v_mps: float, duration_s: float):
    pose, normal = start, []
    for _ in range(int(duration_s / 0.02)):
        errors = circle_errors(pose, 0.0, 0.0, radius_m, direction)
        normal.append(errors.normal_m)
        w = circle_following_rate(errors, v_mps, 10.0, 5.0)
        pose = advance(pose, clamp(BaseCommand(v_mps, w), LIMITS), 0.02)
    return np.array(normal)


@pytest.mark.parametrize(("radius_m", "v_mps"), [(1.0, 0.1), (0.45, 0.047)])
@pytest.mark.parametrize("direction", [1, -1])
def test_the_circle_follower_keeps_a_start_on_gamma_on_gamma(radius_m: float, v_mps: float, direction: int) -> None:
    for angle in np.linspace(0, 2 * math.pi, 5, endpoint=False):
        start = Pose2D(radius_m * math.cos(angle), radius_m * math.sin(angle), angle + direction * math.pi / 2)
        normal = _follow_circle(start, radius_m, direction, v_mps, 40.0)
        assert np.max(np.abs(normal)) < 1e-3


@pytest.mark.parametrize(("radius_m", "v_mps"), [(1.0, 0.1), (0.45, 0.047)])
@pytest.mark.parametrize("direction", [1, -1])
@pytest.mark.parametrize("offset_m", [0.05, 0.2])
def test_the_circle_follower_converges_to_gamma_from_outside(
    radius_m: float, v_mps: float, direction: int, offset_m: float
) -> None:
    for heading_error_deg in (-30.0, 0.0, 30.0):
        r = radius_m + offset_m
        start = Pose2D(r, 0.0, direction * math.pi / 2 + math.radians(heading_error_deg))
        normal = _follow_circle(start, radius_m, direction, v_mps, 60.0)
        assert abs(normal[0]) == pytest.approx(offset_m)
        assert np.max(np.abs(normal[-250:])) < 5e-3, "did not settle on Γ"  # the last 5 s


def _random_start(rng: np.random.Generator, target: Pose2D, params: TargetedParams) -> Pose2D:
    r = rng.uniform(params.comfort_radius_m + 0.02, 3.5)
    bearing = rng.uniform(-math.pi, math.pi)
    return Pose2D(target.x + r * math.cos(bearing), target.y + r * math.sin(bearing), rng.uniform(-math.pi, math.pi))


def _check_run(run, target: Pose2D, params: TargetedParams, body_part: bool) -> None:
    for cmd in run.commands:
        assert 0.0 <= cmd.v_mps <= params.limits.max_linear_mps
        assert -params.limits.max_angular_rps <= cmd.w_rps <= params.limits.max_angular_rps
    assert run.records[-1].done, f"not arrived; last phase {run.records[-1].phase}"
    if body_part:
        closest = min(p.distance_to(target) for p in run.poses)
        assert closest >= params.comfort_radius_m - 0.02
    goal, end = desired_pose(target, params), run.poses[-1]
    assert end.distance_to(goal) <= 0.02
    assert abs(math.degrees(wrap_angle(end.theta - goal.theta))) <= 2.0


def test_bounds_comfort_circle_and_final_pose_hold_from_many_starts() -> None:
    rng = np.random.default_rng(2026)
    for _ in range(40):
        target = Pose2D(*rng.uniform(-1.0, 1.0, size=2), theta=rng.uniform(-math.pi, math.pi))
        start = _random_start(rng, target, PARAMS)
        _check_run(_navigate(start, target, PARAMS, True, 0.05, 400.0), target, PARAMS, True)


def test_the_same_holds_when_the_controller_runs_once_per_walking_step() -> None:
    rng = np.random.default_rng(7)
    for _ in range(15):
        target = Pose2D(0.0, 0.0, rng.uniform(-math.pi, math.pi))
        start = _random_start(rng, target, PARAMS)
        _check_run(_navigate(start, target, PARAMS, True, PARAMS.step_period_s, 600.0), target, PARAMS, True)


def test_the_papers_hrp2_parameters_work_too() -> None:
    hrp2 = TargetedParams(comfort_radius_m=1.0, desired_distance_m=1.0, side="left")
    rng = np.random.default_rng(5)
    for _ in range(10):
        target = Pose2D(0.0, 0.0, rng.uniform(-math.pi, math.pi))
        _check_run(_navigate(_random_start(rng, target, hrp2), target, hrp2, True, 0.05, 400.0), target, hrp2, True)


def test_an_object_target_has_no_comfort_circle() -> None:
    target = Pose2D(0.0, 0.0, 0.0)
    start = Pose2D(-0.1, 2.0, -math.pi / 2)  # M* (−y, the right) on the far side: the way crosses Γ's disc
    run = _navigate(start, target, PARAMS, False, 0.05, 400.0)
    _check_run(run, target, PARAMS, False)
    assert "follow_circle" not in {r.phase for r in run.records}
    assert min(p.distance_to(target) for p in run.poses) < PARAMS.comfort_radius_m - 0.02


def test_a_body_part_behind_gamma_is_reached_round_it() -> None:
    target = Pose2D(0.0, 0.0, 0.0)
    start = Pose2D(0.0, 2.0, -math.pi / 2)  # M* (on the right, −y) straight behind Γ
    run = _navigate(start, target, PARAMS, True, 0.05, 400.0)
    _check_run(run, target, PARAMS, True)
    phases = [r.phase for r in run.records]
    assert "follow_circle" in phases
    assert phases.index("walk") < phases.index("follow_circle") < phases.index("pivot_final")


def test_a_target_that_moves_after_arrival_starts_phase_1_again() -> None:
    nav = TargetedNavigator(PARAMS, body_part=True)
    goal = desired_pose(USER, PARAMS)
    assert nav.step(goal, USER).done
    moved = Pose2D(USER.x + 0.3, USER.y, USER.theta)
    assert nav.step(goal, moved).phase == "pivot_to_target"


def test_bad_parameters_are_refused_with_what_was_wrong() -> None:
    inside = TargetedParams(comfort_radius_m=0.6, desired_distance_m=0.5)
    with pytest.raises(ValueError, match="M\\* lies inside Γ"):
        TargetedNavigator(inside, body_part=True).step(Pose2D(2, 0, 0), USER)
    TargetedNavigator(inside, body_part=False).step(Pose2D(2, 0, 0), USER)
    with pytest.raises(ValueError, match="side"):
        TargetedParams(side="behind")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="lambda2"):
        TargetedParams(lambda2=-1.0)


def test_gamma_may_be_centred_on_the_user_rather_than_on_the_limb() -> None:
    user = Pose2D(0.0, 0.0, 0.0)
    forearm = Pose2D(0.15, -0.26, 0.0)  # the right forearm, beside the user and ahead of the head
    params = params_for("user_forearm")
    rng = np.random.default_rng(11)
    for _ in range(8):
        start = _random_start(rng, user, TargetedParams(comfort_radius_m=0.6, desired_distance_m=0.6))
        nav = TargetedNavigator(params, body_part=True)

        def control(pose: Pose2D, nav: TargetedNavigator = nav):
            step = nav.step(pose, forearm, comfort_centre=user)
            return step.command, step, step.done

        run = simulate(start, control, 0.05, 400.0)
        assert run.records[-1].done
        assert min(p.distance_to(user) for p in run.poses) >= params.comfort_radius_m - 0.02
        assert run.poses[-1].distance_to(desired_pose(forearm, params)) <= 0.02
    with pytest.raises(ValueError, match="M\\* lies inside Γ"):
        TargetedNavigator(TargetedParams(comfort_radius_m=0.7, desired_distance_m=0.35, side="right")).step(
            Pose2D(2, 0, 0), forearm, comfort_centre=user
        )


def test_the_icub_parameters_are_known_per_body_part() -> None:
    head, forearm = params_for("user_head"), params_for("user_forearm")
    assert head.comfort_radius_m == forearm.comfort_radius_m == 0.60
    assert (head.desired_distance_m, head.side) == (0.60, "front_right")
    assert (forearm.desired_distance_m, forearm.side) == (0.35, "right")
    with pytest.raises(ValueError, match=r"known: .*user_head"):
        params_for("user_knee")


def test_gamma_is_followed_the_shorter_way_and_left_at_m_star_just_outside_it() -> None:
    """M* 3 cm outside Γ (the forearm's): the robot, held a little inside Γ by the speed cap, must
    still leave Γ towards M* instead of going round again (a regression)."""
    user = Pose2D(0.0, 0.0, 0.0)
    forearm, params = Pose2D(0.15, -0.26, 0.0), params_for("user_forearm")
    rng = np.random.default_rng(0)
    for _ in range(30):
        start = _random_start(rng, user, params)
        nav = TargetedNavigator(params, body_part=True)

        def control(pose: Pose2D, nav: TargetedNavigator = nav):
            step = nav.step(pose, forearm, comfort_centre=user)
            return step.command, step, step.done

        run = simulate(start, control, 0.05, 400.0)
        assert run.records[-1].done
        on_circle = sum(
            run.poses[i].distance_to(run.poses[i + 1])
            for i, record in enumerate(run.records[:-1])
            if record.phase == "follow_circle"
        )
        assert on_circle <= math.pi * params.comfort_radius_m + 0.1
