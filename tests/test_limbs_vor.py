"""The eyes' angles: pointing at the point asked for, counter-rotating as the head turns
(vestibulo-ocular reflex), and saccades between fixations on the main sequence."""

from __future__ import annotations

import numpy as np
import pytest
from limb_fixtures import kinematics
from scipy.spatial.transform import Rotation

from services.limbs.gaze_plan import gaze_points
from services.limbs.vor import eye_angles_towards, gaze_direction
from services.motion.actions import Action
from services.motion.gaze_chain import Fixation
from services.motion.saccade import main_sequence_duration_s
from services.motion.scene_geometry import robot_targets


def test_eye_angles_point_the_gaze_at_the_target() -> None:
    rng = np.random.default_rng(5)
    for _ in range(20):
        rotation = Rotation.from_rotvec(rng.normal(scale=0.3, size=3)).as_matrix()
        origin = rng.normal(scale=0.1, size=3)
        forward = rotation[:, 2]
        point = origin + 0.8 * forward + rng.normal(scale=0.2, size=3)
        angles = eye_angles_towards(point, origin, rotation)
        wanted = (point - origin) / np.linalg.norm(point - origin)
        np.testing.assert_allclose(gaze_direction(angles, rotation), wanted, atol=1e-12)


def test_eyes_counter_rotate_a_turning_head_on_the_robot() -> None:
    """With the neck turned left by ψ the eyes' version towards a distant point drops by ψ
    (the head frame turns, the fixation holds); turned up, the tilt drops."""
    kin = kinematics()
    kin.reset()
    far = np.array([5.0, 0.3, 0.1])
    origin, rotation = kin.eyes_frame_chest()
    rest = eye_angles_towards(far, origin, rotation)
    for psi in (0.1, 0.3):
        kin.set_joints({"neck_yaw": psi})
        origin, rotation = kin.eyes_frame_chest()
        turned = eye_angles_towards(far, origin, rotation)
        assert turned[1] == pytest.approx(rest[1] - psi, abs=0.01)
    kin.set_joints({"neck_yaw": 0.0, "neck_pitch": 0.2})
    origin, rotation = kin.eyes_frame_chest()
    assert eye_angles_towards(far, origin, rotation)[0] == pytest.approx(rest[0] - 0.2, abs=0.01)
    kin.reset()


def test_vergence_grows_as_the_point_nears() -> None:
    near = eye_angles_towards(np.array([0.3, 0.0, 0.0]), np.zeros(3), np.eye(3)[:, [1, 2, 0]])
    far = eye_angles_towards(np.array([3.0, 0.0, 0.0]), np.zeros(3), np.eye(3)[:, [1, 2, 0]])
    assert near[2] > far[2] > 0


def test_eye_angles_refuse_a_point_at_the_eyes() -> None:
    with pytest.raises(ValueError, match="at the eyes"):
        eye_angles_towards(np.zeros(3), np.zeros(3), np.eye(3))


def test_human_like_gaze_shifts_last_the_main_sequence_and_the_baseline_its_eyes_time() -> None:
    action = Action("give", "left")
    targets = robot_targets(action)
    fixations = [Fixation("object", 0.0, 0.3), Fixation("face", 0.3, 1.0)]
    t = np.arange(0, 1.0, 0.001)
    eyes = np.array([0.0, 0.0, 0.2])
    a, b = targets.object_m - eyes, targets.face_m - eyes
    amplitude = np.degrees(np.arccos(a @ b / np.linalg.norm(a) / np.linalg.norm(b)))
    for style, expected_s in (("human_like", main_sequence_duration_s(amplitude)), ("minimum_jerk", 0.25)):
        points = gaze_points(fixations, targets, t, eyes, style)
        moving = np.linalg.norm(np.diff(points, axis=0), axis=1) > 1e-9
        duration = moving.sum() * 0.001
        assert duration == pytest.approx(expected_s, abs=0.003), style
        np.testing.assert_allclose(points[-1], targets.face_m)
        np.testing.assert_allclose(points[0], targets.object_m)
    with pytest.raises(ValueError, match="gaze style"):
        gaze_points(fixations, targets, t, eyes, "fast")
