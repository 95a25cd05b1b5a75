"""``look`` goals in the head and eyes controllers: the head turns smoothly onto the point within
its speed cap and holds it, the eyes fixate it from the measured neck (the VOR), what the neck
cannot reach is left to the eyes, a new goal ends the look, and bad goals are refused saying why."""

from __future__ import annotations

import numpy as np
from limb_fixtures import planner

from schemas.base import Header, Pose, Vector3
from schemas.planner import MotionGoal
from services.limbs.controller import LimbController
from services.limbs.kinematics import RobotKinematics
from services.limbs.look import neck_towards
from services.limbs.vor import eye_angles_towards, gaze_direction
from sim.joints import ALL_JOINTS, HOME_POSTURE, LIMB_JOINTS

MS = 1_000_000
PERIOD_NS = 5 * MS
CAN_FROM_DESK_STANCE = (0.245, -0.12, -0.204)
"""The can on the desk from the drink's start stance, chest frame [m]: 65° below the level axis."""


def _look(
    point: tuple[float, float, float], limb: str = "head", goal_id: str = "look-1", frame: str = "chest"
) -> MotionGoal:
    x, y, z = point
    return MotionGoal(header=Header(stamp_ns=0, frame_id=frame), goal_id=goal_id, limb=limb, action="look",  # type: ignore[arg-type]
                      pose=Pose(position=Vector3(x=x, y=y, z=z)))  # fmt: skip


def _measured() -> dict[str, float]:
    return {name: HOME_POSTURE.get(name, 0.0) for name in ALL_JOINTS}


def _run(ctrl: LimbController, measured: dict[str, float], start_ns: int, ticks: int) -> tuple[list[np.ndarray], list]:
    """Step with a perfect servo (the measured joints are the last command)."""
    commands, updates = [], []
    for k in range(ticks):
        now = start_ns + k * PERIOD_NS
        command, out = ctrl.step(now, measured, now)
        assert command is not None
        measured.update(zip(ctrl.joints, command.tolist(), strict=True))
        commands.append(command.copy())
        updates += out
    return commands, updates


def _head_axis_error_deg(kin: RobotKinematics, neck: np.ndarray, point: np.ndarray) -> float:
    kin.set_joints(dict(zip(LIMB_JOINTS["head"], neck.tolist(), strict=True)) | dict.fromkeys(LIMB_JOINTS["eyes"], 0.0))
    origin, rotation = kin.eyes_frame_chest()
    tilt, version, _ = eye_angles_towards(point, origin, rotation)
    return float(np.rad2deg(np.hypot(tilt, version)))


def test_neck_points_the_head_at_reachable_points_and_clips_at_its_range() -> None:
    kin = RobotKinematics()
    for point in ([1.0, 0.3, 0.4], [0.6, -0.4, 0.0], [0.5, 0.0, -0.1], [2.0, 1.0, 0.2]):
        neck = neck_towards(kin, np.array(point))
        assert _head_axis_error_deg(kin, neck, np.array(point)) < 0.1, point
    low, _ = kin.limits(LIMB_JOINTS["head"])
    neck = neck_towards(kin, np.array(CAN_FROM_DESK_STANCE))
    assert neck[0] == low[0]  # the neck pitches to its limit; the eyes take the rest
    left_to_eyes = _head_axis_error_deg(kin, neck, np.array(CAN_FROM_DESK_STANCE))
    assert 15.0 < left_to_eyes < 35.0  # within the eyes' tilt range (35° down)


def test_head_turns_smoothly_onto_the_point_reports_arrival_and_holds() -> None:
    ctrl = LimbController("head", planner())
    measured = _measured()
    ctrl.step(0, measured, 0)
    point = (0.6, -0.4, 0.0)
    (accepted,) = ctrl.on_goal(_look(point), 0)
    assert accepted.state == "accepted" and "held until the next goal" in accepted.detail
    commands, updates = _run(ctrl, measured, PERIOD_NS, 600)  # 3 s
    speeds = np.abs(np.diff(np.array(commands), axis=0)) / (PERIOD_NS * 1e-9)
    assert speeds.max() <= ctrl.look.max_speed_radps + 1e-9
    assert [u.state for u in updates] == ["succeeded"]
    target = neck_towards(RobotKinematics(), np.array(point))
    np.testing.assert_allclose(commands[-1], target, atol=np.deg2rad(0.5))
    held, more = _run(ctrl, measured, 601 * PERIOD_NS, 200)  # held after arrival, silently
    np.testing.assert_allclose(held[-1], target, atol=np.deg2rad(0.05))
    assert more == []


def test_eyes_fixate_the_point_from_the_measured_neck() -> None:
    ctrl = LimbController("eyes", planner())
    measured = _measured() | {"neck_pitch": np.deg2rad(-40.0), "neck_yaw": np.deg2rad(-18.0)}
    ctrl.step(0, measured, 0)
    (accepted,) = ctrl.on_goal(_look(CAN_FROM_DESK_STANCE, limb="eyes"), 0)
    assert accepted.state == "accepted"
    commands, updates = _run(ctrl, measured, PERIOD_NS, 100)
    assert [u.state for u in updates] == ["succeeded"]
    kin = RobotKinematics()
    kin.set_joints(
        {n: measured[n] for n in LIMB_JOINTS["torso"] + LIMB_JOINTS["head"]} | dict.fromkeys(LIMB_JOINTS["eyes"], 0.0)
    )
    origin, rotation = kin.eyes_frame_chest()
    gaze = gaze_direction(commands[-1], rotation)
    wanted = np.array(CAN_FROM_DESK_STANCE) - origin
    angle = np.rad2deg(np.arccos(np.dot(gaze, wanted) / np.linalg.norm(wanted)))
    assert angle < 0.2


def test_a_new_goal_ends_the_look_and_a_look_preempts_a_plan() -> None:
    ctrl = LimbController("head", planner())
    measured = _measured()
    ctrl.step(0, measured, 0)
    ctrl.on_goal(_look((0.6, -0.4, 0.0)), 0)
    _run(ctrl, measured, PERIOD_NS, 100)
    give = MotionGoal(header=Header(stamp_ns=0), goal_id="give-1", limb="head", action="give", side="right",
                      style="human_like", start_time_ns=900 * MS)  # fmt: skip
    updates = ctrl.on_goal(give, 500 * MS)
    assert updates[-1].state == "accepted" and not ctrl.look.active
    _, running = _run(ctrl, measured, 505 * MS, 200)
    assert "running" in [u.state for u in running if u.goal_id == "give-1"]
    updates = ctrl.on_goal(_look((1.0, 0.3, 0.4), goal_id="look-2"), 1505 * MS)
    assert [(u.goal_id, u.state) for u in updates] == [("give-1", "cancelled"), ("look-2", "accepted")]
    assert ctrl.active is None and ctrl.look.active


def test_bad_look_goals_are_refused_saying_why() -> None:
    head, arm = LimbController("head", planner()), LimbController("right_arm", planner())
    for ctrl in (head, arm):
        ctrl.step(0, _measured(), 0)
    cases = [
        (arm, _look((0.5, 0.0, 0.0), limb="right_arm"), "a look goal is for the head or the eyes"),
        (head, _look((0.5, 0.0, 0.0), frame="map"), "look point in frame 'map': expected the chest frame"),
        (head, _look((0.07, 0.0, 0.17)), "is at the eyes: no direction"),
        (head, MotionGoal(header=Header(stamp_ns=0), goal_id="x", limb="head", action="look"), "needs the point"),
    ]
    for ctrl, goal, message in cases:
        (update,) = ctrl.on_goal(goal, 0)
        assert update.state == "refused" and message in update.detail, update.detail
        assert not ctrl.look.active
