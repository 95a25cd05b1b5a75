"""The planner's tick without the bus: selections, vision and controller reports in; state, base
velocity, arm goals out; stop halts the base in every state; failures say why."""

from __future__ import annotations

import math

import numpy as np
import pytest
from planner_unicycle import advance

from schemas.base import Header
from schemas.bci import Intent
from services.planner.commands import STOP
from services.planner.executor import Executor
from services.planner.geometry import Pose2D
from services.planner.node import PlannerNode
from services.planner.percepts import Sighting
from services.planner.step_gate import StepGate
from services.planner.task_machine import Action, TaskMachine

USER = Pose2D(2.0, 1.0, -math.pi / 2)  # the user's head, facing -y
FOREARM = Pose2D(2.0 - 0.26, 1.0, -math.pi / 2)  # the user's right forearm, 26 cm to its right (-x)


def intent(target: str, kind: str = "direction") -> Intent:
    return Intent(header=Header(stamp_ns=0), set_id=1, stimulus_id=target, frequency_hz=6.0, kind=kind,  # type: ignore[arg-type]
                  target=target, confidence=1.0)  # fmt: skip


def head_matrix(pose: Pose2D, z: float = 1.15) -> np.ndarray:
    """A head frame whose z axis (the HMD marker's) faces ``pose.theta``."""
    m = np.eye(4)
    forward = np.array([math.cos(pose.theta), math.sin(pose.theta), 0.0])
    up = np.array([0.0, 0.0, 1.0])
    m[:3, 0], m[:3, 1], m[:3, 2] = np.cross(up, forward), up, forward
    m[:3, 3] = [pose.x, pose.y, z]
    return m


def node(task: str = "raise_arm") -> PlannerNode:
    n = PlannerNode(TaskMachine(task, selection_timeout_s=30.0), Executor())  # type: ignore[arg-type]
    n.percepts.robot = Pose2D(0.0, 0.0, 0.0)
    return n


def test_raise_arm_starts_in_directional_navigation_and_a_selection_sets_the_velocity() -> None:
    n = node()
    out = n.tick(0)
    assert out.state_changed and out.transition.state == "directional_navigation"
    assert out.transition.display == "directions" and "stop" in out.transition.offer
    assert out.velocity == STOP
    n.intents.append(intent("left"))
    assert n.tick(100_000_000).velocity.w_rps == 0.15  # type: ignore[union-attr]
    n.intents.append(intent("stop", "stop"))
    assert n.tick(200_000_000).velocity == STOP


def test_drink_offers_only_what_vision_recognises() -> None:
    n = node("drink")
    first = n.tick(0)
    assert first.transition.state == "object_manipulation" and list(first.transition.offer) == ["stop"]
    n.percepts.objects["can"] = np.eye(4)
    n.percepts.in_view = {"can"}
    out = n.tick(100_000_000)
    assert out.state_changed and list(out.transition.offer) == ["can", "stop"]


def test_the_marker_switches_to_body_parts_and_stops_the_base() -> None:
    n = node()
    n.tick(0)
    n.intents.append(intent("forward"))
    assert n.tick(100_000_000).velocity.v_mps == 0.1  # type: ignore[union-attr]
    n.percepts.sightings["user_head"] = Sighting(np.eye(4), 150_000_000, ())
    out = n.tick(200_000_000)
    assert out.transition.state == "body_parts" and out.transition.display == "body_parts"
    assert list(out.transition.offer) == ["user_forearm", "stop"]
    assert out.velocity == STOP


def test_targeted_navigation_through_the_step_gate_reaches_m_star_outside_gamma_then_touches() -> None:
    n = node()
    n.tick(0)
    n.percepts.sightings["user_forearm"] = Sighting(np.eye(4), 0, ())
    n.percepts.objects["user_head"] = head_matrix(USER)
    n.percepts.objects["user_forearm"] = head_matrix(FOREARM, 0.7)
    n.machine.state = "body_parts"
    n.intents.append(intent("user_forearm", "body_part"))
    params = n.executor.params_for("user_forearm")
    gate, pose, radius = StepGate(), Pose2D(0.5, -0.5, 0.0), params.comfort_radius_m
    states, closest = [], math.inf
    for k in range(1, 3000):  # 300 s at 0.1 s
        now_s = k * 0.1
        n.percepts.robot = pose
        out = n.tick(round(now_s * 1e9))
        states.append(out.transition.state)
        if out.velocity is not None:
            gate.request(out.velocity, now_s)
        pose = advance(pose, gate.current(now_s), 0.1)
        closest = min(closest, math.hypot(pose.x - USER.x, pose.y - USER.y))
        if out.transition.state != "targeted_navigation" and "targeted_navigation" in states:
            break
    assert "targeted_navigation" in states and out.transition.state == "touching"
    # the forearm's sighting is old: its map memory stands in; the hand goes above it first
    n.percepts.base_T_hand = n.percepts.base_T_palm = np.eye(4)
    first = n.tick(round((now_s + 0.1) * 1e9)).arm_goals
    assert len(first) == 1 and first[0].wrist_in_chest_m[2] > -0.2
    assert closest >= radius - 0.02
    side = FOREARM.theta - math.pi / 2  # the forearm is the user's right one: M* on the user's right
    d = params.desired_distance_m
    goal = Pose2D(FOREARM.x + d * math.cos(side), FOREARM.y + d * math.sin(side), 0)
    assert math.hypot(pose.x - goal.x, pose.y - goal.y) < 0.03


def test_stop_halts_the_base_in_targeted_navigation_and_says_why() -> None:
    n = node()
    n.tick(0)
    n.percepts.objects["user_head"] = head_matrix(USER)
    n.percepts.objects["user_forearm"] = head_matrix(FOREARM, 0.7)
    n.machine.state = "body_parts"
    n.intents.append(intent("user_forearm", "body_part"))
    moving = n.tick(100_000_000)
    assert moving.transition.state == "targeted_navigation" and moving.velocity != STOP
    n.intents.append(intent("stop", "stop"))
    out = n.tick(200_000_000)
    assert out.transition.state == "halted" and out.transition.reason == "stop_selected"
    assert out.velocity == STOP


def test_a_grasp_that_slips_fails_with_its_reason() -> None:
    n = node("drink")
    n.tick(0)
    n.machine.state, n.machine.held_object = "directional_navigation", "can"
    n.percepts.holding["right"] = "can"
    n.tick(100_000_000)
    n.percepts.holding["right"] = ""
    out = n.tick(200_000_000)
    assert out.transition.state == "failed" and out.transition.reason == "grasp_slipped" and out.velocity == STOP


def test_without_memory_a_touch_with_no_fresh_sighting_fails_detection_lost() -> None:
    n = node()
    n.executor.arm_params.use_memory = False
    n.tick(0)
    n.percepts.objects["user_forearm"] = head_matrix(FOREARM, 0.7)
    n.machine.state, n.machine.target = "touching", "user_forearm"
    out = n.tick(100_000_000)
    assert out.transition.state == "failed" and out.transition.reason == "detection_lost" and out.velocity == STOP


@pytest.mark.parametrize(
    "state",
    ["object_manipulation", "grasping", "directional_navigation", "body_parts", "targeted_navigation", "giving",
     "touching", "closing", "lifting", "holding", "lowering", "returning", "halted"],
)  # fmt: skip
def test_a_stop_selection_commands_the_base_to_stop_in_every_state(state: str) -> None:
    n = node("drink" if state in ("object_manipulation", "grasping", "giving") else "raise_arm")
    n.tick(0)
    n.machine.state, n.machine.target = state, "user_forearm"
    n.executor.start(Action("navigate_directional", direction="forward"), 0.05, n.percepts)  # moving
    n.intents.append(intent("stop", "stop"))
    out = n.tick(100_000_000)
    assert out.velocity == STOP, state
    assert out.transition.state in ("halted", "directional_navigation")


def test_a_gripper_that_does_not_close_on_the_forearm_fails_and_says_so() -> None:
    n = node()
    n.tick(0)
    n.machine.state, n.machine.target = "touching", "user_forearm"
    n.percepts.sightings["user_forearm"] = Sighting(np.eye(4), 0, ())
    first = n.machine.on_touch()
    n.executor.start(first.action, 0.0, n.percepts)
    out = n.tick(100_000_000)
    assert out.grasps == ["grasp"] and n.machine.state == "closing"
    out = n.tick(2_500_000_000)
    assert out.transition.state == "failed" and out.transition.reason == "motion_failed" and out.velocity == STOP


def test_an_m_star_inside_gamma_on_the_estimates_is_moved_out_and_the_planner_goes_on() -> None:
    n = node()
    n.tick(0)
    n.percepts.objects["user_head"] = head_matrix(USER)
    n.percepts.objects["user_forearm"] = head_matrix(Pose2D(USER.x - 0.20, USER.y, USER.theta), 0.7)  # M* 0.55 m away
    n.machine.state = "body_parts"
    n.intents.append(intent("user_forearm", "body_part"))
    n.percepts.robot = Pose2D(0.5, -0.5, 0.0)
    out = n.tick(100_000_000)
    assert out.transition.state == "targeted_navigation" and out.velocity != STOP
    navigator = n.executor._navigator
    assert navigator is not None and navigator.params.desired_distance_m >= 0.35 + 0.06


def _approach(n: PlannerNode, jitter_m: float, seconds: float) -> list[str]:
    """Targeted navigation to the forearm with its map estimate jittering by ``jitter_m`` each tick
    (a re-detection); the planner's states, tick by tick."""
    rng = np.random.default_rng(3)
    n.tick(0)
    n.percepts.objects["user_head"] = head_matrix(USER)
    n.machine.state = "body_parts"
    n.intents.append(intent("user_forearm", "body_part"))
    gate, pose, states = StepGate(), Pose2D(0.5, -0.5, 0.0), []
    for k in range(1, round(seconds / 0.1)):
        now_s = k * 0.1
        dx, dy = rng.uniform(-jitter_m, jitter_m, 2)
        n.percepts.objects["user_forearm"] = head_matrix(Pose2D(FOREARM.x + dx, FOREARM.y + dy, FOREARM.theta), 0.7)
        n.percepts.robot = pose
        out = n.tick(round(now_s * 1e9))
        states.append(out.transition.state)
        if out.velocity is not None:
            gate.request(out.velocity, now_s)
        pose = advance(pose, gate.current(now_s), 0.1)
        if out.transition.state != "targeted_navigation" and "targeted_navigation" in states:
            break
    return states


def test_a_target_estimate_that_jitters_near_m_star_is_frozen_and_the_robot_arrives() -> None:
    """The forearm's estimate jumping by up to 5 cm a tick: with the target frozen within 15 cm of
    M* the robot arrives (34 s of sim time), without it it pivots to and fro for 300 s (with 3 cm
    jumps it arrives after 104 s instead of 34 s)."""
    frozen, unfrozen = node(), node()
    unfrozen.executor.freeze_within_m = 0.0
    assert _approach(frozen, 0.05, 300.0)[-1] == "touching"
    assert _approach(unfrozen, 0.05, 300.0)[-1] == "targeted_navigation"  # 300 s: still pivoting
