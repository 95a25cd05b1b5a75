"""The object memory: fusion of sightings, moved objects, ageing, and the camera-to-map carry."""

from __future__ import annotations

import numpy as np
import pytest

from services.vision.object_memory import ObjectMemory, to_map
from services.vision.slam import se3

S = 1_000_000_000


def _pose(x: float, y: float, z: float, yaw: float = 0.0) -> np.ndarray:
    rotation = se3.exp(np.array([0, 0, 0, 0, 0, yaw]))[:3, :3]
    return se3.from_rotation_translation(rotation, np.array([x, y, z]))


def _cov(sigma_m: float, sigma_rad: float = 0.01) -> np.ndarray:
    return np.diag([sigma_m**2] * 3 + [sigma_rad**2] * 3)


def test_repeated_noisy_sightings_converge_and_shrink_the_covariance() -> None:
    rng = np.random.default_rng(0)
    memory = ObjectMemory(drift_m_per_sqrt_s=0.0, drift_rad_per_sqrt_s=0.0)
    truth = np.array([1.0, 0.5, 0.8])
    for i in range(200):
        seen = se3.from_rotation_translation(np.eye(3), truth + rng.normal(0, 0.01, 3))
        entry = memory.observe("can", "object", seen, _cov(0.01), i * S // 15)
    assert np.linalg.norm(entry.map_from_object[:3, 3] - truth) < 0.003  # ≈ 1 cm/√200 per axis
    np.testing.assert_allclose(np.sqrt(entry.covariance[0, 0]), 0.01 / np.sqrt(200), rtol=0.01)
    assert entry.sightings == 200


def test_two_equal_sightings_average() -> None:
    memory = ObjectMemory(drift_m_per_sqrt_s=0.0, drift_rad_per_sqrt_s=0.0)
    memory.observe("can", "object", _pose(1.0, 0.0, 0.8, 0.00), _cov(0.01), 0)
    entry = memory.observe("can", "object", _pose(1.02, 0.0, 0.8, 0.02), _cov(0.01), S)
    np.testing.assert_allclose(entry.map_from_object[:3, 3], [1.01, 0.0, 0.8], atol=1e-9)
    np.testing.assert_allclose(se3.log(entry.map_from_object)[5], 0.01, atol=1e-6)


def test_an_object_out_of_view_keeps_its_pose_and_grows_uncertain() -> None:
    memory = ObjectMemory(drift_m_per_sqrt_s=0.002)
    memory.observe("user_head", "body_part", _pose(2.0, 1.0, 1.1), _cov(0.003), 0)
    later = memory.objects(stamp_ns=20 * S)[0]
    np.testing.assert_allclose(later.map_from_object[:3, 3], [2.0, 1.0, 1.1])
    np.testing.assert_allclose(later.covariance[0, 0], 0.003**2 + 0.002**2 * 20)
    assert later.last_seen_ns == 0


def test_a_moved_object_replaces_the_memory_instead_of_averaging() -> None:
    memory = ObjectMemory()
    memory.observe("can", "object", _pose(1.0, 0.0, 0.8), _cov(0.005), 0)
    entry = memory.observe("can", "object", _pose(1.5, 0.3, 0.8), _cov(0.005), S)
    np.testing.assert_allclose(entry.map_from_object[:3, 3], [1.5, 0.3, 0.8])
    assert memory.replaced == 1


def test_to_map_composes_poses_and_carries_the_camera_uncertainty_with_the_lever_arm() -> None:
    camera = _pose(0.5, 0.0, 1.0, yaw=0.3)
    in_camera = se3.from_rotation_translation(np.eye(3), np.array([0.0, 0.0, 2.0]))
    no_camera_error = np.zeros((6, 6))
    pose, cov = to_map(camera, no_camera_error, in_camera, _cov(0.01))
    np.testing.assert_allclose(pose, camera @ in_camera)
    np.testing.assert_allclose(np.trace(cov[:3, :3]), 3 * 0.01**2)  # a rotation keeps the trace
    # only a camera yaw error: the object's position error grows with its distance from the origin
    yaw_only = np.diag([0, 0, 0, 0, 0, 0.01**2])
    _, cov_yaw = to_map(camera, yaw_only, in_camera, np.zeros((6, 6)))
    p = pose[:3, 3]
    np.testing.assert_allclose(cov_yaw[0, 0] + cov_yaw[1, 1], 0.01**2 * (p[0] ** 2 + p[1] ** 2), rtol=1e-9)
    # Monte Carlo check of the first-order carry
    rng = np.random.default_rng(2)
    camera_cov = np.diag([1e-6] * 3 + [1e-5] * 3)
    samples = np.array(
        [(se3.exp(rng.multivariate_normal(np.zeros(6), camera_cov)) @ camera @ in_camera)[:3, 3] for _ in range(4000)]
    )
    _, predicted = to_map(camera, camera_cov, in_camera, np.zeros((6, 6)))
    np.testing.assert_allclose(np.cov(samples.T), predicted[:3, :3], rtol=0, atol=0.08 * predicted[:3, :3].max())


def test_bad_sightings_are_refused_with_a_reason() -> None:
    memory = ObjectMemory()
    with pytest.raises(ValueError, match=r"can: pose must be \(4, 4\)"):
        memory.observe("can", "object", np.eye(3), _cov(0.01), 0)
    bad = _pose(1, 0, 0)
    bad[0, 3] = np.nan
    with pytest.raises(ValueError, match="must be finite"):
        memory.observe("can", "object", bad, _cov(0.01), 0)
    memory.observe("can", "object", _pose(1, 0, 0), _cov(0.01), 5 * S)
    with pytest.raises(ValueError, match="older than the last one"):
        memory.observe("can", "object", _pose(1, 0, 0), _cov(0.01), 4 * S)
    with pytest.raises(ValueError, match="drift must be >= 0"):
        ObjectMemory(drift_m_per_sqrt_s=-1)
