"""The can detector against the simulator's ground truth: accuracy, recall, no false detection,
and never a distractor can (same size, other artwork; same size, part of the artwork shared)."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import cv2
import numpy as np
import pytest
from vision_can_fixtures import fixture_can_detector, fixture_can_model, fixture_rig  # noqa: F401 (fixtures)

from services.vision.textured.detector import CanDetector
from services.vision.textured.eval_scene import EvaluationRig, seeded_can_views, stage_can_view
from services.vision.textured.evaluation import evaluate
from services.vision.textured.model import CanFeatureModel
from services.vision.textured.verify import verify_label
from sim.distractors import DISTRACTOR_BODIES, DISTRACTOR_XY
from sim.world import CAN_BODY


@pytest.mark.slow
def test_targets_on_seeded_views_can_within_10_mm_recall_95_and_no_false_detection(
    can_detector: CanDetector, rig: EvaluationRig
) -> None:
    figures, records = evaluate(can_detector, n_can_views=20, n_distractor_views=4, n_empty_views=4, seed=0, rig=rig)
    can = figures["can"]
    assert isinstance(can, dict)
    print(figures)
    assert can["p95_mm"] < 10.0 and can["median_mm"] < 10.0
    assert can["recall"] >= 0.95, [r.reason for r in records if r.kind == "can" and not np.isfinite(r.error_mm)]
    assert figures["false_detections"] == 0


def test_the_label_check_passes_the_can_and_fails_both_distractors(
    can_model: CanFeatureModel, can_detector: CanDetector, rig: EvaluationRig
) -> None:
    """At the *true* pose of each can: only the real one matches the known label."""
    label = cv2.cvtColor(can_model.label_rgb, cv2.COLOR_RGB2GRAY)
    k = rig.intrinsics.matrix()
    checked = 0
    for view in seeded_can_views(6, seed=5):
        stage_can_view(rig, view)
        gray = cv2.cvtColor(rig.render()[0], cv2.COLOR_RGB2GRAY)
        for name in (CAN_BODY, *DISTRACTOR_BODIES):
            truth = rig.truth(name)
            check = verify_label(gray, label, truth.rotation, truth.position, k, can_model.radius_m, can_model.height_m)
            if check.score == -1.0:
                continue  # too little of it in view to judge
            checked += 1
            if name == CAN_BODY:
                assert check.score > can_detector.min_label_score, f"the can scored {check.score:.2f}"
            else:
                assert check.score < can_detector.min_label_score, f"{name} scored {check.score:.2f}"
    assert checked >= 10


def test_the_distractors_alone_in_view_are_never_reported(can_detector: CanDetector, rig: EvaluationRig) -> None:
    for view in seeded_can_views(4, seed=11):
        stage_can_view(rig, view)
        rig.place_can(CAN_BODY, None, 0.0)
        # look at each distractor in turn, from where the can was seen
        for name in DISTRACTOR_BODIES:
            rig.look_at(np.array([*DISTRACTOR_XY[name], 0.611]), (320.0, 240.0))
            rgb, depth = rig.render()
            result = can_detector.detect(rgb, depth, rig.intrinsics)
            assert result.detections == (), f"{name} taken for the can at {result.detections[0].position_m}"
            assert result.reason


def test_a_detection_reports_a_consistent_pose_covariance_and_box(
    can_detector: CanDetector, rig: EvaluationRig
) -> None:
    stage_can_view(rig, seeded_can_views(1, seed=2, distance_m=(0.8, 0.8))[0])
    rgb, depth = rig.render()
    result = can_detector.detect(rgb, depth, rig.intrinsics)
    assert result.reason is None and len(result.detections) == 1
    can = result.detections[0]
    truth = rig.truth()
    assert can.object_id == "can"
    assert np.linalg.norm(can.position_m - truth.position) < 0.01
    assert np.allclose(can.rotation.T @ can.rotation, np.eye(3), atol=1e-9)
    assert can.rotation[:, 2] @ truth.rotation[:, 2] > np.cos(np.deg2rad(3))  # the axis
    q = can.quaternion_xyzw
    assert np.isclose(np.linalg.norm(q), 1.0)
    assert can.covariance.shape == (6, 6) and np.allclose(can.covariance, can.covariance.T)
    assert np.all(np.linalg.eigvalsh(can.covariance) >= 0) and np.all(np.diag(can.covariance) > 0)
    assert 0.0 < can.confidence <= 1.0
    k = rig.intrinsics
    u = k.fx * truth.position[0] / truth.position[2] + k.cx
    v = k.fy * truth.position[1] / truth.position[2] + k.cy
    x, y, w, h = can.box_xywh
    assert x <= u <= x + w and y <= v <= y + h
    assert 0.45 < w / h < 0.9  # a can's outline seen from the side and a little above


def test_detection_is_deterministic(can_detector: CanDetector, rig: EvaluationRig) -> None:
    stage_can_view(rig, seeded_can_views(1, seed=4)[0])
    rgb, depth = rig.render()
    a = can_detector.detect(rgb, depth, rig.intrinsics)
    b = can_detector.detect(rgb.copy(), depth.copy(), rig.intrinsics)
    assert len(a.detections) == len(b.detections) == 1
    assert np.array_equal(a.detections[0].position_m, b.detections[0].position_m)
    assert np.array_equal(a.detections[0].covariance, b.detections[0].covariance)
