"""Quaternion regression: unit-norm outputs, immune to q → −q flips, recovers a known rotation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from services.motion import quaternions as Q
from services.motion.quaternion_regression import QuaternionTrajectoryModel


def _head_turns(n: int, seed: int) -> tuple[list[np.ndarray], list[np.ndarray]]:
    rng = np.random.default_rng(seed)
    times, quats = [], []
    for _ in range(n):
        t = np.linspace(0.0, 1.2, 121)
        s = np.clip(t / 1.2, 0, 1)
        yaw = np.deg2rad(40.0) * (10 * s**3 - 15 * s**4 + 6 * s**5) + np.deg2rad(1.0) * rng.standard_normal()
        pitch = np.deg2rad(15.0) * np.sin(np.pi * s)
        times.append(t)
        quats.append(Q.from_euler_ypr(np.column_stack([yaw, pitch, 0.1 * yaw])))
    return times, quats


def test_outputs_are_unit_norm_and_follow_the_demonstrations() -> None:
    times, quats = _head_turns(10, seed=0)
    model = QuaternionTrajectoryModel().fit(times, quats)
    q = model.predict(times[0])
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
    mean_ypr = np.mean([Q.to_euler_ypr(d) for d in quats], axis=0)
    assert np.max(np.abs(Q.to_euler_ypr(q) - mean_ypr)) < np.deg2rad(1.5)


def test_sign_flips_in_the_data_change_nothing() -> None:
    times, quats = _head_turns(8, seed=1)
    rng = np.random.default_rng(5)
    flipped = [q * np.where(rng.random(len(q)) < 0.5, -1.0, 1.0)[:, None] for q in quats]
    a = QuaternionTrajectoryModel().fit(times, quats).predict(times[0])
    b = QuaternionTrajectoryModel().fit(times, flipped).predict(times[0])
    # same rotations: |a · b| = 1 row by row
    np.testing.assert_allclose(np.abs(np.sum(a * b, axis=1)), 1.0, atol=1e-9)


def test_log_exp_and_euler_round_trip() -> None:
    rng = np.random.default_rng(2)
    v = rng.normal(size=(50, 3)) * 0.8
    np.testing.assert_allclose(Q.log_map(Q.exp_map(v)), v, atol=1e-12)
    ypr = rng.uniform(-1.0, 1.0, size=(50, 3))
    np.testing.assert_allclose(Q.to_euler_ypr(Q.from_euler_ypr(ypr)), ypr, atol=1e-12)
    a, b = Q.exp_map(rng.normal(size=(5, 3))), Q.exp_map(rng.normal(size=(5, 3)))
    np.testing.assert_allclose(Q.multiply(Q.conjugate(a), Q.multiply(a, b)), b, atol=1e-12)


def test_positive_yaw_turns_left_and_positive_pitch_looks_down() -> None:
    q = Q.from_euler_ypr(np.array([[np.pi / 2, 0, 0], [0, np.pi / 2, 0]]))
    np.testing.assert_allclose(Rotation.from_quat(q[0]).apply([1, 0, 0]), [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(Rotation.from_quat(q[1]).apply([1, 0, 0]), [0, 0, -1], atol=1e-12)


def test_bad_quaternions_are_named() -> None:
    with pytest.raises(Q.QuaternionError, match=r"shape \(n, 4\)"):
        Q.as_quaternions(np.zeros((3, 3)))
    with pytest.raises(Q.QuaternionError, match="zero quaternion"):
        Q.as_quaternions(np.zeros((2, 4)))
    times, quats = _head_turns(4, seed=3)
    model = QuaternionTrajectoryModel().fit(times, quats)
    with pytest.raises(ValueError, match="within 150° of it"):
        model.to_tangent(Q.from_euler_ypr(np.array([[np.deg2rad(-160.0), 0.0, 0.0]])))
