"""Interaction (seed 001, IV-B): eq. (9) hand goals, approach and raise-arm waypoints, the touch
test of eq. (10), the mouth and straw offsets (checked against the simulated user)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from services.planner.interaction import (
    MOUTH_IN_MARKER_M,
    STRAW_TIP_FROM_GRIP_M,
    approach_waypoints,
    drink_hand_goal,
    hand_goal,
    invert,
    mouth_in_robot,
    raise_arm_waypoints,
    touch_contact,
    transform,
    within_reach,
)


def _rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def _random_transform(rng: np.random.Generator) -> np.ndarray:
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    q *= np.sign(np.linalg.det(q))
    return transform(q, rng.uniform(-1, 1, size=3))


def test_eq9_chains_camera_and_object_and_puts_the_hand_on_the_object() -> None:
    rng = np.random.default_rng(9)
    for _ in range(20):
        m_t_c, c_t_o = _random_transform(rng), _random_transform(rng)
        goal = hand_goal(m_t_c, c_t_o)
        point_in_o = rng.uniform(-0.1, 0.1, size=3)
        expected = m_t_c[:3, :3] @ (c_t_o[:3, :3] @ point_in_o + c_t_o[:3, 3]) + m_t_c[:3, 3]
        assert goal[:3, :3] @ point_in_o + goal[:3, 3] == pytest.approx(expected)
        assert invert(goal) @ goal == pytest.approx(np.eye(4))  # O_T_H* = I: hand frame = object frame


def test_a_bad_transform_is_refused_naming_it() -> None:
    with pytest.raises(ValueError, match="C_T_O must be a finite 4x4"):
        hand_goal(np.eye(4), np.eye(3))
    bent = np.eye(4)
    bent[0, 1] = 0.5
    with pytest.raises(ValueError, match="M_T_C's rotation"):
        hand_goal(bent, np.eye(4))


def test_the_pre_grasp_waypoint_is_offset_and_keeps_the_orientation() -> None:
    goal = transform(_rot_z(0.3), np.array([0.25, -0.1, 0.1]))
    pre, last = approach_waypoints(goal, np.array([-0.08, 0.0, 0.05]))
    assert pre[:3, 3] == pytest.approx([0.17, -0.1, 0.15])
    assert pre[:3, :3] == pytest.approx(goal[:3, :3]) and last == pytest.approx(goal)


def test_raise_arm_waypoints_touch_from_above_and_lift_along_z() -> None:
    w = raise_arm_waypoints(np.array([0.3, -0.1, 0.0]), clearance_m=0.08, press_depth_m=0.03, lift_m=0.15)
    assert w.above == pytest.approx([0.3, -0.1, 0.08])
    assert w.touch == pytest.approx([0.3, -0.1, -0.03])
    assert w.lifted - w.touch == pytest.approx([0, 0, 0.15])
    with pytest.raises(ValueError, match="lift"):
        raise_arm_waypoints(np.zeros(3), lift_m=0.0)


def test_touch_fires_only_above_the_threshold_once_the_hand_weight_is_removed() -> None:
    hand_weight = np.array([0.0, 0.0, -4.0])
    assert not touch_contact(hand_weight, threshold_n=2.0, bias_n=hand_weight)
    assert touch_contact(hand_weight, threshold_n=2.0)  # without the bias the weight alone would fire
    assert not touch_contact(hand_weight + np.array([0, 0, 1.9]), 2.0, bias_n=hand_weight)
    assert touch_contact(hand_weight + np.array([0, 0, 2.1]), 2.0, bias_n=hand_weight)
    with pytest.raises(ValueError, match="τF"):
        touch_contact(np.zeros(3), 0.0)
    with pytest.raises(ValueError, match="wrist force"):
        touch_contact(np.array([np.nan, 0, 0]), 1.0)


def test_the_straw_tip_ends_at_the_mouth() -> None:
    mouth = np.array([0.32, 0.05, 0.28])
    rot = _rot_z(-0.4)
    goal = drink_hand_goal(mouth, rot)
    assert goal[:3, 3] + STRAW_TIP_FROM_GRIP_M == pytest.approx(mouth)
    assert goal[:3, :3] == pytest.approx(rot)


def test_the_mouth_offset_matches_the_simulated_user() -> None:
    from sim import layout as L
    from sim.people import PersonLook, add_user

    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    for name in ("shirt", "trousers", "chair", "marker"):
        spec.add_material(name=name)
    add_user(spec, L.USER_SEAT, PersonLook("shirt", "trousers", "chair"), "marker")
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    marker, mouth = data.site("hmd_marker"), data.site("user_mouth")
    in_marker = marker.xmat.reshape(3, 3).T @ (mouth.xpos - marker.xpos)
    assert in_marker == pytest.approx(MOUTH_IN_MARKER_M, abs=1e-3)
    world_t_marker = transform(marker.xmat.reshape(3, 3), marker.xpos)
    assert mouth_in_robot(np.eye(4), world_t_marker) == pytest.approx(mouth.xpos, abs=1e-3)


def test_reach_check() -> None:
    shoulder = np.array([0.0, -0.12, 0.2])
    assert within_reach(shoulder + np.array([0.3, 0, 0]), shoulder, 0.35)
    assert not within_reach(shoulder + np.array([0.3, 0.2, 0]), shoulder, 0.35)
