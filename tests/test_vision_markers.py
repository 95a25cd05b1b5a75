"""The marker pipeline on synthetic images of known pose: accuracy, depth fusion, the IPPE
ambiguity, the covariance, the head and mouth offsets, and bad input."""

from __future__ import annotations

import logging

import numpy as np
import pytest
from vision_synthetic import INTRINSICS, marker_pose, render_marker

from schemas.vision import Detection, Detections
from services.sim.camera import Intrinsics
from services.vision.depth_refine import fit_plane, intersect_ray, quad_centre
from services.vision.marker_detections import marker_detections
from services.vision.marker_evaluation import rotation_error_deg
from services.vision.markers import MarkerConfig, MarkerDetector
from services.vision.pose_ambiguity import PoseCandidate, resolve_ambiguity
from services.vision.user_head import HEAD_IN_MARKER_M, MOUTH_IN_MARKER_M, head_position, offset_covariance
from sim.textures import HMD_MARKER_ID

POSES = [
    (0.8, (0.0, 0.0, 0.0), (0.0, 0.0)),
    (1.0, (20.0, -15.0, 10.0), (60.0, -40.0)),
    (1.2, (-25.0, 10.0, 70.0), (-90.0, 50.0)),
    (1.3, (10.0, 30.0, -30.0), (30.0, 80.0)),
]


@pytest.fixture(scope="module")
def detector() -> MarkerDetector:
    return MarkerDetector()


@pytest.mark.parametrize(("distance", "tilt", "offset"), POSES)
def test_depth_fusion_beats_plain_ippe(detector, distance, tilt, offset) -> None:
    rotation, position = marker_pose(distance, tilt, offset)
    rgb, depth = render_marker(rotation, position)
    [fused] = detector.detect(rgb, depth, INTRINSICS)
    [plain] = detector.detect(rgb, None, INTRINSICS)
    assert fused.marker_id == plain.marker_id == HMD_MARKER_ID
    assert fused.depth_refined and not plain.depth_refined
    fused_mm = np.linalg.norm(fused.position_m - position) * 1e3
    plain_mm = np.linalg.norm(plain.position_m - position) * 1e3
    assert fused_mm < 1.0
    assert fused_mm < plain_mm
    assert rotation_error_deg(fused.rotation, rotation) < 0.5
    assert fused.confidence > plain.confidence
    assert np.allclose(fused.rotation.T @ fused.rotation, np.eye(3), atol=1e-9)
    assert np.linalg.det(fused.rotation) == pytest.approx(1.0)


def test_pose_value_is_consistent(detector) -> None:
    rotation, position = marker_pose(1.0, (10.0, 5.0, 0.0), (20.0, 10.0))
    [marker] = detector.detect(*render_marker(rotation, position), INTRINSICS)
    cov = marker.covariance
    assert cov.shape == (6, 6) and np.allclose(cov, cov.T) and np.all(np.linalg.eigvalsh(cov) > 0)
    x, y, w, h = marker.bbox_px
    projected = INTRINSICS.matrix() @ position
    centre = projected[:2] / projected[2]
    assert x < centre[0] < x + w and y < centre[1] < y + h
    assert 40 < w < 60  # 8 cm at 1 m with f = 579 px: 46 px
    quaternion = marker.quaternion_xyzw()
    assert np.linalg.norm(quaternion) == pytest.approx(1.0)
    assert np.allclose(marker.transform()[:3, 3], marker.position_m)
    # the refined corners lie on the image of the marker's corners
    assert np.allclose(quad_centre(marker.corners_px), centre, atol=0.3)


def test_depth_normal_overrules_the_reprojection_error() -> None:
    """The wrong IPPE solution can have the smaller reprojection error; the depth normal decides."""
    right = PoseCandidate(np.diag([1.0, -1.0, -1.0]), np.array([0.0, 0.0, 1.0]), 0.30)
    tilt = np.deg2rad(25.0)
    turned = np.array([[1, 0, 0], [0, np.cos(tilt), -np.sin(tilt)], [0, np.sin(tilt), np.cos(tilt)]])
    wrong = PoseCandidate(right.rotation @ turned, np.array([0.0, 0.0, 1.0]), 0.25)
    by_depth = resolve_ambiguity([wrong, right], plane_normal=np.array([0.0, 0.0, -1.0]))
    assert by_depth.chosen is right and by_depth.cue == "depth_normal" and not by_depth.ambiguous
    by_error = resolve_ambiguity([wrong, right], plane_normal=None)
    assert by_error.chosen is wrong and by_error.ambiguous  # ratio 1.2 < 2: flagged
    clear = PoseCandidate(right.rotation @ turned, right.translation_m, 3.0)
    assert not resolve_ambiguity([right, clear], plane_normal=None).ambiguous
    with pytest.raises(ValueError, match="at least one pose candidate"):
        resolve_ambiguity([], None)


def test_plane_fit_ignores_outliers_and_recovers_the_plane() -> None:
    rng = np.random.default_rng(0)
    normal = np.array([0.2, -0.1, -1.0]) / np.linalg.norm([0.2, -0.1, -1.0])
    basis = np.linalg.svd(normal[None, :])[2][1:]
    points = np.array([0.0, 0.0, 1.1]) + rng.uniform(-0.03, 0.03, (500, 2)) @ basis
    points += 0.001 * rng.standard_normal((500, 1)) * normal
    points[:40] += 0.3 * normal  # another surface
    plane = fit_plane(points)
    assert abs(plane.normal @ normal) == pytest.approx(1.0, abs=1e-4)
    assert plane.normal @ plane.centroid < 0  # faces the camera
    assert plane.n_points == pytest.approx(460, abs=5)
    assert plane.residual_rms_m == pytest.approx(0.001, rel=0.15)
    hit = intersect_ray(plane, np.array([319.5, 239.5]), INTRINSICS.matrix())
    assert hit is not None and abs(normal @ hit - normal @ [0.0, 0.0, 1.1]) < 2e-4
    with pytest.raises(ValueError, match=r"needs \(n >= 3, 3\) points"):
        fit_plane(np.zeros((2, 3)))


def test_quad_centre_is_the_projected_centre() -> None:
    rotation, position = marker_pose(0.9, (35.0, -20.0, 15.0), (100.0, 60.0))
    half = 0.04
    corners = np.array([[-half, half, 0], [half, half, 0], [half, -half, 0], [-half, -half, 0]])
    projected = (position + corners @ rotation.T) @ INTRINSICS.matrix().T
    centre = INTRINSICS.matrix() @ position
    assert np.allclose(quad_centre(projected[:, :2] / projected[:, 2:]), centre[:2] / centre[2], atol=1e-9)


def test_head_and_mouth_offsets_match_the_scene() -> None:
    """The offsets in user_head.py against the compiled scene's user_head / user_mouth sites."""
    import mujoco

    from sim.scene import build_scene

    model = build_scene()
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    marker_rotation = data.site("hmd_marker").xmat.reshape(3, 3)
    marker_position = data.site("hmd_marker").xpos
    for site, offset in (("user_head", HEAD_IN_MARKER_M), ("user_mouth", MOUTH_IN_MARKER_M)):
        expected = marker_rotation.T @ (data.site(site).xpos - marker_position)
        assert np.allclose(offset, expected, atol=1e-9), site


def test_head_follows_the_marker_and_its_uncertainty_grows_with_the_lever(detector) -> None:
    rotation, position = marker_pose(1.1, (0.0, 20.0, 0.0))
    [marker] = detector.detect(*render_marker(rotation, position), INTRINSICS)
    truth = position + rotation @ HEAD_IN_MARKER_M
    assert np.linalg.norm(head_position(marker) - truth) < 2e-3
    assert np.trace(offset_covariance(marker, HEAD_IN_MARKER_M)) > np.trace(marker.covariance[:3, :3])
    assert np.allclose(offset_covariance(marker, np.zeros(3)), marker.covariance[:3, :3])


def test_unknown_ids_are_ignored() -> None:
    rotation, position = marker_pose(1.0, (0.0, 0.0, 0.0))
    other = MarkerDetector(MarkerConfig(marker_sides_m={3: 0.08}))
    assert other.detect(*render_marker(rotation, position), INTRINSICS) == []
    with pytest.raises(ValueError, match="unknown ArUco dictionary 'DICT_9X9'"):
        MarkerDetector(MarkerConfig(dictionary="DICT_9X9"))


def test_depth_without_readings_falls_back_to_colour(detector) -> None:
    """0 and NaN are "no reading": the marker is still found, from the colour image alone."""
    rotation, position = marker_pose(1.0, (10.0, 0.0, 0.0))
    rgb, depth = render_marker(rotation, position)
    for missing in (np.zeros_like(depth), np.full_like(depth, np.nan)):
        [marker] = detector.detect(rgb, missing, INTRINSICS)
        assert not marker.depth_refined
        assert np.linalg.norm(marker.position_m - position) < 0.03
    holed = depth.copy()
    holed[::2] = np.nan  # half the rows missing: still plenty to fit the plane
    [marker] = detector.detect(rgb, holed, INTRINSICS)
    assert marker.depth_refined and np.linalg.norm(marker.position_m - position) < 1e-3


def test_depth_that_disagrees_is_not_trusted(detector) -> None:
    rotation, position = marker_pose(1.0, (0.0, 0.0, 0.0))
    rgb, depth = render_marker(rotation, position)
    [marker] = detector.detect(rgb, depth * 1.5, INTRINSICS)  # a wrong depth scale
    assert not marker.depth_refined


@pytest.mark.parametrize(
    ("rgb", "depth", "intrinsics", "reason"),
    [
        ("gray", "ok", "ok", r"rgb8 \(uint8, shape \(H, W, 3\)\), got uint8 with shape \(480, 640\)"),
        ("float", "ok", "ok", "got float32"),
        ("small", "ok", "ok", "rgb image is 320x240 but the calibration is for 640x480"),
        ("ok", "small", "ok", r"depth image has shape \(240, 320\) but the calibration is for \(480, 640\)"),
        ("ok", "uint16", "ok", r"depth image must be float metres \(32FC1\), got uint16"),
        ("ok", "inf", "ok", "infinite or negative"),
        ("ok", "ok", None, "no camera calibration yet"),
        ("ok", "ok", "nan", "fx, fy must be finite and > 0"),
    ],
)
def test_bad_frames_give_no_detection_and_a_logged_reason(detector, caplog, rgb, depth, intrinsics, reason) -> None:
    good_rgb, good_depth = render_marker(*marker_pose(1.0, (0.0, 0.0, 0.0)))
    images = {
        "ok": (good_rgb, good_depth),
        "gray": (good_rgb[..., 0], None),
        "float": (good_rgb.astype(np.float32), None),
        "small": (good_rgb[::2, ::2], good_depth[::2, ::2]),
        "uint16": (None, (good_depth * 1000).astype(np.uint16)),
        "inf": (None, np.where(good_depth > 2, np.inf, good_depth).astype(np.float32)),
    }
    calibration = {"ok": INTRINSICS, None: None, "nan": Intrinsics(640, 480, float("nan"), 579.4, 319.5, 239.5)}
    frame_rgb = images[rgb][0]
    frame_depth = images[depth][1]
    with caplog.at_level(logging.WARNING, logger="services.vision.markers"):
        assert detector.detect(frame_rgb, frame_depth, calibration[intrinsics]) == []
    assert any("marker frame skipped" in r.message for r in caplog.records)
    assert any(__import__("re").search(reason, r.message) for r in caplog.records), caplog.text


def test_detections_for_the_wire(detector) -> None:
    rotation, position = marker_pose(1.0, (0.0, 15.0, 0.0))
    [marker] = detector.detect(*render_marker(rotation, position), INTRINSICS)
    marker_msg, head_msg = marker_detections([marker])
    assert (marker_msg.object_id, marker_msg.kind, head_msg.object_id, head_msg.kind) == (
        "marker_7",
        "marker",
        "user_head",
        "body_part",
    )
    assert head_msg.bbox == marker_msg.bbox == list(marker.bbox_px)
    p = head_msg.pose.position
    assert np.allclose([p.x, p.y, p.z], head_position(marker))
    q = marker_msg.pose.orientation
    assert np.allclose([q.x, q.y, q.z, q.w], marker.quaternion_xyzw())
    # a round trip through the wire's JSON
    wire = Detections(header={"stamp_ns": 5, "frame_id": "head_camera_optical", "seq": 0}, detections=[marker_msg])
    assert Detections.model_validate_json(wire.model_dump_json()) == wire
    assert isinstance(head_msg, Detection)
