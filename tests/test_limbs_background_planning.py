"""Plans computed off the tick (``LimbController(background=True)``, what the service runs): the
tick holds or keeps sampling meanwhile, the goal is accepted or refused exactly at its due tick
(``min(start, max(start − 1 s, arrival + allowance))``, independent of the worker process's speed), and the plan taken up is
the one the in-tick mode computes."""

from __future__ import annotations

import numpy as np
from limb_fixtures import human_model, planner

from schemas.base import Header, Pose, Vector3
from schemas.planner import MotionGoal
from services.limbs.controller import LimbController
from services.limbs.kinematics import RobotKinematics
from services.limbs.plans import MotionPlanner
from services.limbs.status import StatusUpdate
from sim.joints import ALL_JOINTS, HOME_POSTURE

MS = 1_000_000
TICK = 5 * MS


def _goal(limb: str, goal_id: str, start_ns: int, **fields: object) -> MotionGoal:
    values: dict[str, object] = {"action": "give", "side": "right", "style": "human_like"} | fields
    return MotionGoal(header=Header(stamp_ns=0), goal_id=goal_id, limb=limb, start_time_ns=start_ns, **values)  # type: ignore[arg-type]


def _measured() -> dict[str, float]:
    return {name: HOME_POSTURE.get(name, 0.0) for name in ALL_JOINTS}


def _run(ctrl: LimbController, ticks: range) -> tuple[list[np.ndarray], list[tuple[int, StatusUpdate]]]:
    commands, statuses = [], []
    for k in ticks:
        command, updates = ctrl.step(k * TICK, _measured(), k * TICK)
        assert command is not None
        commands.append(command.copy())
        statuses += [(k * TICK, u) for u in updates]
    return commands, statuses


def test_the_plan_is_taken_up_at_its_due_tick_and_equals_the_in_tick_plan() -> None:
    background = LimbController("right_arm", planner(), background=True, plan_allowance_s=0.1)
    inline = LimbController("right_arm", MotionPlanner(human_model(), RobotKinematics()))  # its own MjData
    try:
        background.step(0, _measured(), 0)
        inline.step(0, _measured(), 0)
        assert background.on_goal(_goal("right_arm", "g1", 500 * MS), 0) == []  # nothing decided yet
        assert [u.state for u in inline.on_goal(_goal("right_arm", "g1", 500 * MS), 0)] == ["accepted"]
        commands, statuses = _run(background, range(1, 160))
        held = commands[: 100 * MS // TICK - 1]
        assert all((c == commands[0]).all() for c in held), "the posture moved before the plan was due"
        (accepted_at, accepted) = statuses[0]
        assert accepted.state == "accepted" and accepted_at == 100 * MS, (accepted_at, accepted)
        assert background.active is not None and inline.active is not None
        np.testing.assert_array_equal(background.active.reference, inline.active.reference)
        np.testing.assert_array_equal(background.active.plan.wrist_m, inline.active.plan.wrist_m)
        assert background.plans_late in (0, 1)
    finally:
        background.close()


def test_a_refusal_from_the_plan_comes_at_the_due_tick_and_the_running_goal_continues() -> None:
    ctrl = LimbController("right_arm", planner(), background=True, plan_allowance_s=0.05)
    try:
        ctrl.step(0, _measured(), 0)
        ctrl.on_goal(_goal("right_arm", "g1", 100 * MS), 0)
        _, first = _run(ctrl, range(1, 40))
        assert [u.state for _, u in first][:2] == ["accepted", "running"]
        far = Pose(position=Vector3(x=1.5, y=0.0, z=0.0))
        assert ctrl.on_goal(_goal("right_arm", "g2", 800 * MS, style="minimum_jerk", pose=far), 40 * TICK) == []
        _, later = _run(ctrl, range(40, 60))
        refused = [(t, u) for t, u in later if u.goal_id == "g2"]
        assert len(refused) == 1 and refused[0][0] == 40 * TICK + 50 * MS
        assert refused[0][1].state == "refused" and "out of reach" in refused[0][1].detail
        assert "goal 'g1' continues" in refused[0][1].detail
        assert ctrl.active is not None and ctrl.active.goal.goal_id == "g1"
    finally:
        ctrl.close()


def test_a_newer_goal_supersedes_a_pending_one_and_lost_states_fail_it() -> None:
    ctrl = LimbController("head", planner(), background=True, plan_allowance_s=0.1)
    try:
        ctrl.step(0, _measured(), 0)
        assert ctrl.on_goal(_goal("head", "g1", 600 * MS), 0) == []
        (superseded,) = ctrl.on_goal(_goal("head", "g2", 600 * MS, side="left"), TICK)
        assert (superseded.goal_id, superseded.state) == ("g1", "cancelled") and "g2" in superseded.detail
        statuses = []
        for k in range(2, 20):  # the states stop at tick 1: stale after 50 ms, before g2 is due
            statuses += ctrl.step(k * TICK, _measured(), TICK)[1]
        failed = [u for u in statuses if u.goal_id == "g2"]
        assert [u.state for u in failed] == ["failed"] and "before it started" in failed[0].detail
        assert ctrl.pending is None and ctrl.active is None
    finally:
        ctrl.close()


def test_the_take_up_tick_depends_on_the_start_only_when_the_goal_arrives_early_enough() -> None:
    """Two arrivals of one goal (start 1.5 s) 0.2 s apart: the same take-up tick (start − 1 s) and the
    same commands, so a lockstep run does not depend on when the sender's loop sent the goal."""
    runs = []
    for arrival_tick in (10, 50):  # 0.05 s and 0.25 s: both at least the allowance before start − 1 s
        ctrl = LimbController("torso", planner(), background=True)
        try:
            ctrl.step(0, _measured(), 0)
            _run(ctrl, range(1, arrival_tick))
            assert ctrl.on_goal(_goal("torso", "g1", 1500 * MS), arrival_tick * TICK) == []
            commands, statuses = _run(ctrl, range(arrival_tick, 400))
            accepted = [t for t, u in statuses if u.state == "accepted"]
            assert accepted == [500 * MS], statuses[:2]
            runs.append(np.array(commands[400 - arrival_tick - 300 :]))
        finally:
            ctrl.close()
    np.testing.assert_array_equal(runs[0], runs[1])
    late = LimbController("torso", planner(), background=True)
    try:  # arriving 0.9 s before the start: taken up after the allowance, not at start − 1 s
        late.step(0, _measured(), 0)
        late.on_goal(_goal("torso", "g2", 1500 * MS), 600 * MS)
        _, statuses = _run(late, range(120, 200))
        assert [t for t, u in statuses if u.state == "accepted"] == [850 * MS]
    finally:
        late.close()
