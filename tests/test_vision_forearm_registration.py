"""Registration of the forearm template on synthetic depth images of known pose: FPFH + RANSAC +
ICP recovers the pose without a guess, ICP alone tracks it from a nearby one, an empty scene is
rejected, the result is deterministic, and the pieces (flips, covariance) keep their invariants."""

from __future__ import annotations

import numpy as np
import pytest

from services.vision.forearm.crop import coarse_crop
from services.vision.forearm.detection import FOREARM_OBJECT_ID
from services.vision.forearm.point_cloud import back_project, transform_points
from services.vision.forearm.pose_quality import pose_covariance, visible_fitness
from services.vision.forearm.registration import ForearmRegistration, symmetry_candidates
from services.vision.forearm.template_recording import record_template
from services.vision.forearm.tracker import ForearmTracker
from services.vision.forearm.views import ForearmScene
from services.vision.marker_evaluation import rotation_error_deg
from tests.forearm_synthetic import DEFAULT_POSE, INTRINSICS, pose, splat_depth


@pytest.fixture(scope="module")
def template():
    scene = ForearmScene()
    try:
        return record_template(scene)
    finally:
        scene.close()


@pytest.fixture(scope="module")
def registration(template):
    return ForearmRegistration().fit(template)


def _errors(found: np.ndarray, truth: np.ndarray) -> tuple[float, float]:
    return float(np.linalg.norm(found[:3, 3] - truth[:3, 3]) * 1e3), rotation_error_deg(found[:3, :3], truth[:3, :3])


@pytest.mark.parametrize(
    "truth",
    [DEFAULT_POSE, pose((-0.1, 0.05, 0.7), (-100.0, -30.0, 0.0)), pose((0.0, 0.15, 1.2), (-105.0, -15.0, 5.0))],
)
def test_registration_recovers_a_known_pose_without_a_guess(template, registration, truth) -> None:
    depth = splat_depth(template.points_m, truth)
    points, _ = back_project(depth, INTRINSICS)
    result = registration.register(points[points[:, 2] < 1.7], depth, INTRINSICS)
    assert result.accepted, result.reason
    position_mm, angle_deg = _errors(result.T_camera_forearm, truth)
    # loose: the splatted silhouette grows by a pixel (1.7 mm at 1 m), which tilts the fit; the
    # 2 cm target is asserted on rendered, noisy views in test_vision_forearm_scene.py
    assert position_mm < 5.0 and angle_deg < 2.5
    assert result.visibility.fitness > 0.95


def test_the_same_frame_gives_the_same_pose(template, registration) -> None:
    depth = splat_depth(template.points_m, DEFAULT_POSE)
    points, _ = back_project(depth, INTRINSICS)
    points = points[points[:, 2] < 1.7]
    first = registration.register(points, depth, INTRINSICS)
    second = registration.register(points, depth, INTRINSICS)
    # RANSAC is seeded; Open3D's threads only reorder floating-point sums (1e-15 differences)
    assert np.allclose(first.T_camera_forearm, second.T_camera_forearm, rtol=0.0, atol=1e-9)


def test_icp_tracks_from_a_nearby_pose(template, registration) -> None:
    depth = splat_depth(template.points_m, DEFAULT_POSE)
    points, _ = back_project(depth, INTRINSICS)
    points = points[points[:, 2] < 1.7]
    at_truth = registration.refine(points, DEFAULT_POSE, depth, INTRINSICS)
    nudge = pose((0.015, -0.01, 0.01), (3.0, -2.0, 2.0))
    result = registration.refine(points, DEFAULT_POSE @ nudge, depth, INTRINSICS)
    assert result.accepted, result.reason
    # 1.8 cm and 4° away, ICP lands where it lands when started at the truth (the splat's optimum)
    position_mm, angle_deg = _errors(result.T_camera_forearm, at_truth.T_camera_forearm)
    assert position_mm < 0.5 and angle_deg < 0.2
    assert _errors(result.T_camera_forearm, DEFAULT_POSE)[0] < 3.0


def test_a_wall_alone_is_not_a_forearm(template, registration) -> None:
    wall = np.full((INTRINSICS.height, INTRINSICS.width), 1.2, np.float32)
    wall += np.linspace(0.0, 0.3, INTRINSICS.width, dtype=np.float32)[None, :]  # a slanted wall
    points, _ = back_project(wall, INTRINSICS, stride=2)
    result = registration.register(points, wall, INTRINSICS)
    assert not result.accepted and result.reason


def test_a_template_floating_in_front_of_the_depth_fails_the_free_space_check(template, registration) -> None:
    depth = splat_depth(template.points_m, DEFAULT_POSE)
    truth = visible_fitness(
        DEFAULT_POSE, registration.template_points_, registration.template_normals_, depth, INTRINSICS, 0.012
    )
    closer = pose((0.0, 0.0, -0.05), (0.0, 0.0, 0.0)) @ DEFAULT_POSE  # 5 cm nearer the camera
    floating = visible_fitness(
        closer, registration.template_points_, registration.template_normals_, depth, INTRINSICS, 0.012
    )
    assert truth.fitness > 0.95 and floating.fitness < 0.2 and floating.usable > 100


def test_the_tracker_reports_a_detection_with_its_box(template, registration) -> None:
    depth = splat_depth(template.points_m, DEFAULT_POSE)
    tracker = ForearmTracker(registration)
    first = tracker.update(depth, INTRINSICS, coarse_crop(0.4, 1.7))
    second = tracker.update(depth, INTRINSICS, None)
    assert len(first) == 1 and len(second) == 1
    assert not first[0].tracked and second[0].tracked
    detection = second[0]
    assert detection.object_id == FOREARM_OBJECT_ID
    assert np.allclose(np.linalg.norm(detection.quaternion_xyzw()), 1.0)
    assert 0.0 < detection.confidence <= 1.0
    projected = transform_points(DEFAULT_POSE, template.points_m)
    u = projected[:, 0] / projected[:, 2] * INTRINSICS.fx + INTRINSICS.cx
    x, _, w, _ = detection.bbox_px
    assert x >= u.min() - 3 and x + w <= u.max() + 3  # the box holds the visible template's image
    assert np.all(np.linalg.eigvalsh(detection.covariance) > 0)


def test_symmetry_candidates_turn_about_the_centroid(template) -> None:
    candidates = symmetry_candidates(template.points_m, rolls=6)
    centroid = template.points_m.mean(axis=0)
    assert len(candidates) == 12 and np.allclose(candidates[0], np.eye(4))
    angles = []
    for candidate in candidates:
        assert np.linalg.det(candidate[:3, :3]) == pytest.approx(1.0)
        assert np.allclose(candidate[:3, :3] @ centroid + candidate[:3, 3], centroid)  # the centroid stays
        angles.append(rotation_error_deg(candidate[:3, :3], np.eye(3)))
    assert np.allclose(sorted(angles[:6]), [0.0, 60.0, 60.0, 120.0, 120.0, 180.0], atol=1e-6)
    assert np.allclose(angles[6], 180.0)  # end to end
    # the rolls keep the long axis; the end-to-end turn reverses it
    _, _, axes = np.linalg.svd(template.points_m - centroid, full_matrices=False)
    assert np.allclose(candidates[3][:3, :3] @ axes[0], axes[0]) and np.allclose(
        candidates[6][:3, :3] @ axes[0], -axes[0]
    )


def test_pose_covariance_moves_rotation_uncertainty_into_position_by_the_lever_arm() -> None:
    information = np.diag([1e4, 1e4, 1e4, 1e6, 1e6, 1e6])  # ω [rad] then δt [m]
    at_origin = pose_covariance(information, np.zeros(3), 1.0, 0.0)
    assert np.allclose(np.diag(at_origin)[:3], 1e-6) and np.allclose(np.diag(at_origin)[3:], 1e-4)
    far = pose_covariance(information, np.array([0.0, 0.0, 1.0]), 1.0, 0.0)
    # 1 m along z: rotation about x and y moves the object sideways by σ_ω · 1 m, not along z
    assert far[0, 0] == pytest.approx(1e-6 + 1e-4, rel=1e-6) and far[2, 2] == pytest.approx(1e-6, rel=1e-6)
    assert np.allclose(far, far.T) and np.all(np.linalg.eigvalsh(far) > 0)
    assert np.allclose(pose_covariance(information * np.nan, np.zeros(3), 1.0, 0.0), np.eye(6))
