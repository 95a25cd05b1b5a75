"""Bad input to the forearm pipeline: an empty result with a logged reason, never an exception;
missing depth pixels (0, NaN) are no reading, not bad input."""

from __future__ import annotations

import logging
from dataclasses import replace

import numpy as np
import pytest

from services.vision.forearm.crop import coarse_crop, user_forearm_crop
from services.vision.forearm.point_cloud import OrientedBox, make_transform
from services.vision.forearm.registration import ForearmRegistration
from services.vision.forearm.template_recording import record_template
from services.vision.forearm.tracker import ForearmTracker
from services.vision.forearm.views import ForearmScene
from tests.forearm_synthetic import DEFAULT_POSE, INTRINSICS, splat_depth


@pytest.fixture(scope="module")
def registration():
    scene = ForearmScene()
    try:
        return ForearmRegistration().fit(record_template(scene))
    finally:
        scene.close()


@pytest.fixture(scope="module")
def good_depth(registration):
    return splat_depth(registration.template_points_, DEFAULT_POSE)


def _reject(registration, caplog, depth, intrinsics=INTRINSICS, crop=None) -> str:
    tracker = ForearmTracker(registration)
    with caplog.at_level(logging.WARNING, logger="services.vision.forearm.tracker"):
        assert tracker.update(depth, intrinsics, crop or coarse_crop()) == []
    assert tracker.last_reason is not None
    assert tracker.last_reason in caplog.text
    return tracker.last_reason


def test_depth_all_nan_or_all_zero(registration, caplog) -> None:
    shape = (INTRINSICS.height, INTRINSICS.width)
    for depth in (np.full(shape, np.nan, np.float32), np.zeros(shape, np.float32)):
        assert "no reading at all" in _reject(registration, caplog, depth)


def test_depth_of_the_wrong_shape_type_or_values(registration, caplog) -> None:
    assert "shape (240, 320)" in _reject(registration, caplog, np.ones((240, 320), np.float32))
    assert "float metres" in _reject(registration, caplog, np.ones((480, 640), np.uint16))
    inf = np.ones((480, 640), np.float32)
    inf[3, 4] = np.inf
    assert "infinite or negative" in _reject(registration, caplog, inf)
    assert "no depth image" in _reject(registration, caplog, None)


def test_missing_or_broken_calibration(registration, caplog, good_depth) -> None:
    assert "no camera calibration" in _reject(registration, caplog, good_depth, intrinsics=None)
    assert "fx, fy must be finite" in _reject(registration, caplog, good_depth, intrinsics=replace(INTRINSICS, fx=0.0))


def test_an_empty_crop(registration, caplog, good_depth) -> None:
    behind = make_transform(np.eye(3), np.array([0.0, 0.0, -5.0]))  # the user "seen" 5 m behind the camera
    reason = _reject(registration, caplog, good_depth, crop=user_forearm_crop(behind))
    assert "the crop holds no depth reading" in reason


def test_a_crop_with_too_few_points(registration, caplog, good_depth) -> None:
    sliver = OrientedBox(DEFAULT_POSE, np.full(3, -0.01), np.full(3, 0.01))  # 2 cm of the forearm's top
    assert "fewer than 150" in _reject(registration, caplog, good_depth, crop=sliver)


def test_holes_in_the_depth_are_no_reading_not_bad_input(registration, good_depth) -> None:
    holed = good_depth.copy()
    rng = np.random.default_rng(0)
    holed[rng.random(holed.shape) < 0.3] = np.nan
    holed[rng.random(holed.shape) < 0.1] = 0.0
    found = ForearmTracker(registration).update(holed, INTRINSICS, coarse_crop(0.4, 1.7))
    assert len(found) == 1
    assert np.linalg.norm(found[0].position_m - DEFAULT_POSE[:3, 3]) < 0.005


def test_a_tracker_needs_a_fitted_registration() -> None:
    with pytest.raises(ValueError, match=r"call \.fit\(template\) first"):
        ForearmTracker(ForearmRegistration())
