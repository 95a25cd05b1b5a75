"""Head and torso orientations map to the iCub's neck and torso joints as the simulated model moves."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from services.motion import quaternions as Q
from services.motion.icub_joint_map import (
    NECK_JOINTS,
    TORSO_JOINTS,
    clip_to_limits,
    head_orientation,
    neck_joints,
    torso_joints,
    torso_orientation,
)


def _rotation(data: mujoco.MjData, body: str) -> np.ndarray:
    return data.body(body).xmat.reshape(3, 3).copy()


@pytest.fixture(scope="module")
def model_and_data() -> tuple[mujoco.MjModel, mujoco.MjData]:
    from sim import layout as L
    from sim.scene import SceneConfig, build_scene

    model = build_scene(SceneConfig.at(L.ROBOT_START, base_mode="planar"))
    return model, mujoco.MjData(model)


def _set(model: mujoco.MjModel, data: mujoco.MjData, angles: dict[str, float]) -> None:
    data.qpos[:] = model.qpos0
    for name, value in angles.items():
        data.qpos[model.jnt_qposadr[model.joint(name).id]] = value
    mujoco.mj_kinematics(model, data)


def _relative_in_base(model, data, parent: str, child: str, angles: dict[str, float]) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Rotation of ``child`` relative to ``parent`` since the zero posture, in the base frame's axes."""
    _set(model, data, {})
    base = data.site("base_frame").xmat.reshape(3, 3).copy()
    rel0 = _rotation(data, parent).T @ _rotation(data, child)
    parent0 = _rotation(data, parent)
    _set(model, data, angles)
    rel = _rotation(data, parent).T @ _rotation(data, child)
    turn_in_parent = rel @ rel0.T  # child's turn in the parent's axes
    to_base = base.T @ parent0
    return to_base @ turn_in_parent @ to_base.T


def test_torso_joints_reproduce_the_models_orientation(model_and_data) -> None:  # type: ignore[no-untyped-def]
    model, data = model_and_data
    rng = np.random.default_rng(0)
    for _ in range(5):
        angles = rng.uniform(-0.3, 0.3, 3)
        measured = _relative_in_base(model, data, "root_link", "chest", dict(zip(TORSO_JOINTS, angles, strict=True)))
        predicted = Rotation.from_quat(torso_orientation(angles)[0]).as_matrix()
        np.testing.assert_allclose(measured, predicted, atol=1e-9)
        np.testing.assert_allclose(torso_joints(torso_orientation(angles))[0], angles, atol=1e-12)


def test_neck_joints_reproduce_the_models_orientation(model_and_data) -> None:  # type: ignore[no-untyped-def]
    model, data = model_and_data
    rng = np.random.default_rng(1)
    for _ in range(5):
        angles = rng.uniform(-0.3, 0.3, 3)
        measured = _relative_in_base(model, data, "chest", "head", dict(zip(NECK_JOINTS, angles, strict=True)))
        predicted = Rotation.from_quat(head_orientation(angles)[0]).as_matrix()
        np.testing.assert_allclose(measured, predicted, atol=1e-9)
        np.testing.assert_allclose(neck_joints(head_orientation(angles))[0], angles, atol=1e-12)


def test_signs_in_words_and_limits() -> None:
    left = Q.from_euler_ypr(np.array([[0.3, 0.0, 0.0]]))  # yaw left
    assert neck_joints(left)[0, 2] == pytest.approx(0.3)  # neck_yaw positive turns left
    assert torso_joints(left)[0, 2] == pytest.approx(-0.3)  # torso_yaw positive turns right
    down = Q.from_euler_ypr(np.array([[0.0, 0.2, 0.0]]))  # pitch down / lean forward
    assert neck_joints(down)[0, 0] == pytest.approx(-0.2) and torso_joints(down)[0, 0] == pytest.approx(0.2)
    clipped, which = clip_to_limits(NECK_JOINTS, np.array([[0.5, 0.0, 1.2]]))
    assert which == ["neck_pitch", "neck_yaw"] and clipped[0, 2] == pytest.approx(0.873)
