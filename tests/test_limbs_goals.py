"""Goal handling of a limb controller on the in-memory bus: refusals that say why, pre-emption,
holding without joint states and recovering, and the posture held throughout."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator

import numpy as np
import pytest
from limb_fixtures import human_model, kinematics, planner

from schemas.base import Header, Pose, Vector3
from schemas.planner import MotionGoal, MotionStatus
from schemas.robot import Clock, JointCommand, JointState
from services.limbs.controller import LimbController
from services.limbs.main import LimbConfig, run
from services.limbs.plans import MotionPlanner
from services.memory_bus import MemoryBus, MemoryNetwork
from services.motion.actions import Action
from services.motion.demonstrations.generator import generate_demonstrations
from services.motion.scene_geometry import robot_targets
from services.motion.task_conditioned import TaskConditionedModel
from sim.joints import ALL_JOINTS, HOME_POSTURE

MS = 1_000_000


def _goal(limb: str = "head", goal_id: str = "g1", start_ns: int | None = 500 * MS, **fields: object) -> MotionGoal:
    values: dict[str, object] = {"action": "give", "side": "right", "style": "human_like"} | fields
    return MotionGoal(header=Header(stamp_ns=0), goal_id=goal_id, limb=limb, start_time_ns=start_ns, **values)  # type: ignore[arg-type]


def _measured() -> dict[str, float]:
    return {name: HOME_POSTURE.get(name, 0.0) for name in ALL_JOINTS}


def test_refusals_name_what_was_wrong() -> None:
    ctrl = LimbController("head", planner())
    ctrl.step(100 * MS, _measured(), 100 * MS)
    cases = [
        (_goal(action="reach"), "action 'reach' is not one this controller knows: expected one of ['place', 'give']"),
        (_goal(side=""), "side '' is not one of ['left', 'centre', 'right']"),
        (_goal(start_ns=50 * MS), "start time 0.050 s is in the past (sim time is 0.100 s)"),
        (_goal(limb="torso"), "is for limb 'torso', this controller drives 'head'"),
        (
            _goal(style="minimum_jerk", pose=Pose(position=Vector3(x=0.9, y=-0.1, z=0.0))),
            "is out of reach: arm and torso together stay",
        ),
        (
            _goal(pose=Pose(position=Vector3(x=0.2, y=-0.1, z=0.0))),
            "a wrist point (pose) is a goal for style 'minimum_jerk' only",
        ),
    ]
    for goal, message in cases:
        (update,) = ctrl.on_goal(goal, 100 * MS)
        assert update.state == "refused" and message in update.detail, update.detail
        assert update.detail.endswith("holding posture")
        command, _ = ctrl.step(105 * MS, _measured(), 105 * MS)
        assert command is not None and list(command) == [0.0, 0.0, 0.0]  # the head held at home


def test_a_reachable_pose_is_accepted_by_the_baseline() -> None:
    ctrl = LimbController("right_arm", planner())
    ctrl.step(0, _measured(), 0)
    (update,) = ctrl.on_goal(
        _goal("right_arm", style="minimum_jerk", pose=Pose(position=Vector3(x=0.2, y=-0.15, z=-0.05))), 0
    )
    assert update.state == "accepted"


def test_a_second_goal_pre_empts_the_first_and_a_bad_one_does_not() -> None:
    ctrl = LimbController("torso", planner())
    ctrl.step(0, _measured(), 0)
    assert [u.state for u in ctrl.on_goal(_goal("torso", "g1"), 0)] == ["accepted"]
    for k in range(1, 150):  # into the movement
        ctrl.step(k * 5 * MS, _measured(), k * 5 * MS)
    bad = ctrl.on_goal(_goal("torso", "g2", action="look"), 750 * MS)
    assert [u.state for u in bad] == ["refused"] and "goal 'g1' continues" in bad[0].detail
    updates = ctrl.on_goal(_goal("torso", "g3", start_ns=1200 * MS, side="left"), 750 * MS)
    assert [(u.goal_id, u.state) for u in updates] == [("g1", "cancelled"), ("g3", "accepted")]
    assert "pre-empted by goal 'g3'" in updates[0].detail


def test_lost_joint_states_hold_the_posture_and_recover() -> None:
    ctrl = LimbController("head", planner(), state_timeout_s=0.05)
    ctrl.step(0, _measured(), 0)
    ctrl.on_goal(_goal("head", start_ns=10 * MS, side="left"), 0)
    last = None
    for k in range(1, 60):
        last, _ = ctrl.step(k * 5 * MS, _measured(), k * 5 * MS)
    assert last is not None
    statuses = []
    held: np.ndarray | None = last
    for k in range(60, 100):  # states stop at 0.295 s
        command, updates = ctrl.step(k * 5 * MS, _measured(), 59 * 5 * MS)
        statuses += updates
        if k * 5 * MS - 59 * 5 * MS > 50 * MS:
            assert command is not None and (command == held).all()
        else:
            held = command  # still fresh: the goal runs on
    states = [(u.state, u.detail) for u in statuses]
    assert ("failed" in [s for s, _ in states]) and any("lost sim/joint_states" in d for _, d in states)
    assert any(s == "holding" and "holding the last command" in d for s, d in states)
    refused = ctrl.on_goal(_goal("head", "g2", start_ns=600 * MS), 500 * MS)
    assert refused[0].state == "refused" and "no recent sim/joint_states" in refused[0].detail
    _, back = ctrl.step(500 * MS, _measured(), 500 * MS)
    assert [u.state for u in back] == ["holding"] and "are back after" in back[0].detail
    assert ctrl.on_goal(_goal("head", "g3", start_ns=600 * MS), 500 * MS)[0].state == "accepted"


class _Stack:
    """The head controller's ``run`` on a memory bus, driven by clock and joint-state messages."""

    def __init__(self) -> None:
        self.network = MemoryNetwork()
        self.bus = MemoryBus(self.network)
        self.stop = threading.Event()
        self.statuses: list[MotionStatus] = []
        self.commands: list[JointCommand] = []
        self._subs = [
            self.bus.subscribe("motion/status/{limb}", "head", callback=lambda r: self.statuses.append(r.message)),  # type: ignore[arg-type]
            self.bus.subscribe("cmd/joints/{group}", "head", callback=lambda r: self.commands.append(r.message)),  # type: ignore[arg-type]
        ]
        cfg = LimbConfig(limb="head")
        ctrl = LimbController("head", planner())
        self.thread = threading.Thread(target=run, args=(self.bus, cfg, self.stop, ctrl), daemon=True)
        assert human_model() is not None
        self.clock = self.bus.publisher("sim/clock")
        self.states = self.bus.publisher("sim/joint_states")
        self.goals = self.bus.publisher("motion/goal/{limb}", "head")

    def tick(self, stamp_ns: int, with_state: bool = True) -> None:
        if with_state:
            names = list(ALL_JOINTS)
            self.states.publish(
                JointState(
                    header=self.states.header(stamp_ns), name=names, position=[HOME_POSTURE.get(n, 0.0) for n in names]
                )
            )
        self.clock.publish(Clock(header=self.clock.header(stamp_ns)))
        time.sleep(0.002)

    def wait(self, condition: Callable[[], bool], timeout_s: float = 5.0) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if condition():
                return True
            time.sleep(0.005)
        return False


@pytest.fixture
def stack() -> Iterator[_Stack]:
    s = _Stack()
    s.thread.start()
    time.sleep(0.05)
    yield s
    s.stop.set()
    s.thread.join(timeout=5)
    assert not s.thread.is_alive()


def test_the_service_loop_reports_on_the_bus(stack: _Stack) -> None:
    stack.tick(0)
    assert stack.wait(lambda: len(stack.commands) >= 1)
    stack.goals.publish(_goal("head", "bad", action="retract"))
    stack.tick(5 * MS)
    assert stack.wait(lambda: any(s.state == "refused" for s in stack.statuses))
    refused = next(s for s in stack.statuses if s.state == "refused")
    assert refused.goal_id == "bad" and "action 'retract'" in refused.detail and refused.limb == "head"
    for k in range(2, 20):
        stack.tick(k * 5 * MS, with_state=False)
    assert stack.wait(lambda: any(s.state == "holding" for s in stack.statuses))
    stack.tick(100 * MS)
    assert stack.wait(lambda: any("are back" in s.detail for s in stack.statuses))
    assert all(c.position == [0.0, 0.0, 0.0] for c in stack.commands)  # held at home throughout


def test_a_seat_between_the_demonstrated_ones() -> None:
    """Beyond the paper: a goal at a seat bearing on the arc runs the task-conditioned model; off the
    arc, for the baseline, or without the model, it is refused saying why."""
    demos = generate_demonstrations(4, seed=0)
    conditioned = {"give": TaskConditionedModel("give").fit(demos)}
    p = MotionPlanner(human_model(), kinematics(), conditioned=conditioned)
    ctrl = LimbController("right_arm", p)
    ctrl.step(0, _measured(), 0)
    (accepted,) = ctrl.on_goal(_goal("right_arm", seat_bearing_rad=-0.65), 0)
    assert accepted.state == "accepted", accepted.detail
    plan = p.plan(Action("give", "right"), "human_like", seat_bearing_rad=-0.65)
    goal = robot_targets(Action("give", "right"), seat_bearing_rad=-0.65).wrist_goal_m
    assert np.linalg.norm(plan.wrist_m[-1] - goal) < 0.01
    for goal_msg, message in (
        (_goal("right_arm", "g2", seat_bearing_rad=2.0), "off the arc of seats"),
        (_goal("right_arm", "g3", seat_bearing_rad=0.3, style="minimum_jerk"), "for style 'human_like' only"),
        (_goal("right_arm", "g4", seat_bearing_rad=0.3, action="place"), "no task-conditioned model of 'place'"),
    ):
        (update,) = ctrl.on_goal(goal_msg, 0)
        assert update.state == "refused" and message in update.detail, update.detail
