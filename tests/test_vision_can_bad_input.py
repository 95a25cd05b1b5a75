"""Bad frames give an empty result with a reason (logged), never an exception."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import logging

import numpy as np
import pytest
from vision_can_fixtures import fixture_can_detector, fixture_can_model, fixture_rig  # noqa: F401 (fixtures)

from services.vision.textured.detector import CanDetector
from services.vision.textured.eval_scene import EvaluationRig, seeded_can_views, stage_can_view
from services.vision.textured.tracker import CanTracker


@pytest.fixture(scope="module")
def frame(rig: EvaluationRig) -> tuple[np.ndarray, np.ndarray]:
    stage_can_view(rig, seeded_can_views(1, seed=2, distance_m=(0.8, 0.8))[0])
    return rig.render()


def refused(detector: CanDetector, rgb: object, depth: object, intrinsics, caplog: pytest.LogCaptureFixture) -> str:
    with caplog.at_level(logging.WARNING, logger="surrogate.vision.can"):
        result = detector.detect(rgb, depth, intrinsics)  # type: ignore[arg-type]
    assert result.detections == () and result.refused and result.reason
    assert result.reason in caplog.text, "the reason is logged"
    return result.reason


def test_a_frame_of_the_wrong_size_is_refused(can_detector, rig, frame, caplog) -> None:
    rgb, depth = frame
    reason = refused(can_detector, rgb[::2, ::2], depth, rig.intrinsics, caplog)
    assert "shape (240, 320, 3), expected (480, 640, 3)" in reason
    reason = refused(can_detector, rgb, depth[:, :320], rig.intrinsics, caplog)
    assert "depth image has shape (480, 320), expected (480, 640)" in reason


def test_a_frame_of_the_wrong_encoding_is_refused(can_detector, rig, frame, caplog) -> None:
    rgb, depth = frame
    assert "dtype float64, expected uint8" in refused(can_detector, rgb / 255.0, depth, rig.intrinsics, caplog)
    assert "expected a numpy array" in refused(can_detector, rgb.tobytes(), depth, rig.intrinsics, caplog)
    grey = rgb[..., 0]
    assert "expected (480, 640, 3)" in refused(can_detector, grey, depth, rig.intrinsics, caplog)
    depth_mm = (depth * 1000).astype(np.uint16)
    assert "dtype uint16, expected float32 metres" in refused(can_detector, rgb, depth_mm, rig.intrinsics, caplog)


@pytest.mark.parametrize("missing", [np.nan, 0.0, np.inf])
def test_a_depth_image_without_valid_pixels_is_refused(can_detector, rig, frame, caplog, missing) -> None:
    rgb, depth = frame
    reason = refused(can_detector, rgb, np.full_like(depth, missing), rig.intrinsics, caplog)
    assert "0.0 % valid pixels (finite, > 0), expected at least 5 %" in reason


def test_a_frame_without_calibration_is_refused(can_detector, frame, caplog) -> None:
    rgb, depth = frame
    assert "no camera calibration" in refused(can_detector, rgb, depth, None, caplog)


def test_depth_missing_on_the_can_gives_no_detection_and_says_why(can_detector, rig, frame) -> None:
    rgb, depth = frame
    found = can_detector.detect(rgb, depth, rig.intrinsics)
    assert found.detections, "the intact frame must show the can"
    x, y, w, h = found.detections[0].box_xywh
    holed = depth.copy()
    holed[max(y - h // 2, 0) : y + 2 * h, max(x - w, 0) : x + 2 * w] = np.nan
    result = can_detector.detect(rgb, holed, rig.intrinsics)
    assert result.detections == () and not result.refused
    assert "depth" in (result.reason or "")


def test_the_tracker_survives_bad_frames_and_recovers(can_detector, rig, frame) -> None:
    rgb, depth = frame
    tracker = CanTracker(can_detector, max_misses=1)
    assert tracker.update(rgb, depth, rig.intrinsics).detections
    assert tracker.update(rgb[:100], depth, rig.intrinsics).refused
    assert tracker.mode_ == "lost" and tracker.last_ is not None  # one miss: still remembered
    assert tracker.update(rgb, np.zeros_like(depth), rig.intrinsics).refused
    assert tracker.last_ is None  # two misses: dropped
    assert tracker.update(rgb, depth, rig.intrinsics).detections and tracker.mode_ == "detect"


def test_an_unfitted_detector_is_refused_by_the_tracker() -> None:
    with pytest.raises(ValueError, match=r"fitted CanDetector: call detector.fit\(model\) first"):
        CanTracker(CanDetector())
