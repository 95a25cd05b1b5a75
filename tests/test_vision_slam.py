"""RGB-D SLAM: SE(3) algebra round trips, the pose filter's properties, and drift on rendered
frames along a path of walking and turns with a corrupted base odometry."""

from __future__ import annotations

import numpy as np
import pytest

from services.vision.slam import se3
from services.vision.slam.pose_filter import OdometryNoise, PoseFilter


def _random_twist(rng: np.random.Generator) -> np.ndarray:
    return np.concatenate([rng.normal(0, 0.5, 3), rng.normal(0, 0.8, 3)])


def test_exp_log_round_trip_and_adjoint_identity() -> None:
    rng = np.random.default_rng(0)
    for _ in range(50):
        xi = _random_twist(rng)
        pose = se3.exp(xi)
        np.testing.assert_allclose(pose[:3, :3] @ pose[:3, :3].T, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(se3.log(pose), xi, atol=1e-9)
        other = se3.exp(_random_twist(rng))
        eta = 1e-3 * _random_twist(rng)
        np.testing.assert_allclose(other @ se3.exp(eta), se3.exp(se3.adjoint(other) @ eta) @ other, atol=1e-12)
        np.testing.assert_allclose(se3.inverse(pose) @ pose, np.eye(4), atol=1e-12)


def test_quaternion_round_trip() -> None:
    rng = np.random.default_rng(1)
    for _ in range(20):
        rotation = se3.exp(_random_twist(rng))[:3, :3]
        q = se3.rotation_to_quaternion_xyzw(rotation)
        assert q[3] >= 0
        np.testing.assert_allclose(se3.quaternion_xyzw_to_rotation(q), rotation, atol=1e-12)


def test_prediction_grows_uncertainty_with_motion_and_a_correction_shrinks_it() -> None:
    start = np.diag([1e-6] * 6)
    moving = PoseFilter(np.eye(4), start, OdometryNoise())
    still = PoseFilter(np.eye(4), start, OdometryNoise())
    step = se3.exp(np.array([0.05, 0.0, 0.0, 0.0, 0.02, 0.0]))
    for _ in range(10):
        moving.predict(step)
        still.predict(np.eye(4))
    assert np.trace(moving.covariance) > 2 * np.trace(still.covariance)
    np.testing.assert_allclose(moving.pose, np.linalg.matrix_power(step, 10), atol=1e-12)
    before = moving.pose.copy()
    measured = before @ se3.exp(np.array([0.01, 0.0, 0.0, 0.0, 0.0, 0.0]))
    trace_before = np.trace(moving.covariance)
    moving.correct(measured, np.diag([1e-12] * 6))  # an exact measurement
    np.testing.assert_allclose(moving.pose, measured, atol=1e-6)
    assert np.trace(moving.covariance) < 0.01 * trace_before


def test_correction_is_the_weighted_mean_for_equal_covariances() -> None:
    f = PoseFilter(np.eye(4), np.diag([1e-4] * 6), OdometryNoise())
    f.correct(se3.exp(np.array([0.02, 0, 0, 0, 0, 0])), np.diag([1e-4] * 6))
    np.testing.assert_allclose(se3.log(f.pose), [0.01, 0, 0, 0, 0, 0], atol=1e-9)


def test_filter_refuses_badly_shaped_state() -> None:
    with pytest.raises(ValueError, match=r"must be \(4, 4\) and covariance \(6, 6\)"):
        PoseFilter(np.eye(3), np.eye(6), OdometryNoise())


def test_drift_on_a_path_of_turns_and_steps_beats_the_odometry() -> None:
    """1.5 m of walking and 2 rad of turns (126 frames, noise model on); the odometry is 3 %
    long and drifts 0.02 rad per metre. SLAM's camera position error at the end stays within
    1.5 % of the distance and under half the odometry's."""
    from services.camera.noise_config import CameraNoiseConfig
    from services.vision.marker_views import MarkerScene
    from services.vision.slam.tracker import RgbdSlam
    from tests.slam_path import path_frames, walk

    scene = MarkerScene()
    try:
        poses = walk([(0.6, 0.8), (0.5, -1.2), (0.4, 0.0)], 0.02, 0.04)
        slam = RgbdSlam()
        world_from_map = None
        for frame in path_frames(scene, poses, 1.03, 0.02, CameraNoiseConfig(seed=3)):
            estimate = slam.update(frame.stamp_ns, frame.depth, scene.intrinsics, frame.odom_from_camera)
            if world_from_map is None:
                world_from_map = frame.world_from_camera @ se3.inverse(estimate.map_from_camera)
            truth = se3.inverse(world_from_map) @ frame.world_from_camera
        distance = 1.5
        slam_error = se3.translation_error_m(estimate.map_from_camera, truth)
        odometry_error = se3.translation_error_m(frame.odom_from_camera, truth)
        assert odometry_error > 0.025  # the corruption is there
        assert slam_error < 0.015 * distance
        assert slam_error < 0.5 * odometry_error
        assert np.degrees(se3.rotation_error_rad(estimate.map_from_camera, truth)) < 1.0
        assert estimate.keyframes < len(poses) / 3  # keyframes are kept while they overlap
        # the reported covariance is not absurdly overconfident: error within 5 σ of the position
        sigma = np.sqrt(np.trace(estimate.covariance[:3, :3]))
        assert slam_error < 5 * sigma
    finally:
        scene.close()


def test_frames_out_of_order_are_refused() -> None:
    from services.sim.camera import Intrinsics
    from services.vision.slam.tracker import RgbdSlam

    k = Intrinsics(64, 48, 50.0, 50.0, 31.5, 23.5)
    slam = RgbdSlam()
    depth = np.full((48, 64), 2.0, np.float32)
    slam.update(100, depth, k, np.eye(4))
    with pytest.raises(ValueError, match="not after the previous one"):
        slam.update(100, depth, k, np.eye(4))


def test_quaternion_matches_scipy_near_every_branch() -> None:
    """Shepperd's method against SciPy, on random rotations and near the half turn (where the
    w component vanishes and another component must be taken from the diagonal)."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(2)
    axes = rng.normal(size=(60, 3))
    rotations = [
        *Rotation.random(200, random_state=3),
        *Rotation.from_rotvec(axes / np.linalg.norm(axes, axis=1)[:, None] * (np.pi - 1e-7)),
    ]
    for rotation in rotations:
        expected = rotation.as_quat()
        got = se3.rotation_to_quaternion_xyzw(rotation.as_matrix())
        assert got[3] >= 0 and np.linalg.norm(got) == pytest.approx(1.0)
        assert min(np.abs(got - expected).max(), np.abs(got + expected).max()) < 1e-9


def test_only_every_nth_frame_is_registered() -> None:
    """Frames between registrations keep the prediction: not visual, never a new keyframe; the
    registration's count follows ``register_every``; a count below 1 is refused."""
    from services.sim.camera import Intrinsics
    from services.vision.slam.tracker import RgbdSlam, SlamConfig

    k = Intrinsics(64, 48, 50.0, 50.0, 31.5, 23.5)
    slam = RgbdSlam(SlamConfig(register_every=3))
    calls = []
    register = slam._odometry.register
    slam._odometry.register = lambda *a: calls.append(1) or register(*a)  # type: ignore[method-assign]
    u, v = np.meshgrid(np.arange(64), np.arange(48))
    depth = (2.0 + 0.01 * u + 0.02 * np.sin(v / 5.0)).astype(np.float32)
    estimates = [slam.update(100 * (i + 1), depth, k, np.eye(4)) for i in range(7)]
    assert len(calls) == 2  # frames 4 and 7 (frame 1 is the first keyframe)
    for i in (1, 2, 4, 5):
        assert not estimates[i].visual and not estimates[i].new_keyframe
    assert estimates[3].fitness > 0 and estimates[6].fitness > 0
    with pytest.raises(ValueError, match="register_every must be at least 1"):
        RgbdSlam(SlamConfig(register_every=0))
