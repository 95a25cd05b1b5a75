"""The forearm pipeline in the simulated room, against the scene's ground truth, noise model on:
the issue's target (forearm within 2 cm, median and 95th percentile) on a modest set of seeded
views at 0.6-1.5 m, tracking while the user's arm is raised 10-20 cm, and no detection on views
without the user; the crop placed from the HMD marker holds the arm, resting and raised."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before the first `import mujoco` of the session

import numpy as np
import pytest

from services.vision.forearm.crop import user_forearm_crop
from services.vision.forearm.evaluation import ForearmEvaluationConfig, evaluate_forearm, shoulder_for_lift
from services.vision.forearm.point_cloud import make_transform, transform_points
from services.vision.forearm.views import ForearmScene, people_in_frustum, place_facing_forearm


@pytest.fixture(scope="module")
def evaluation():
    config = ForearmEvaluationConfig(views=6, sequences=1, raise_frames=8, empty_views=3, seed=5)
    return evaluate_forearm(config)


@pytest.mark.slow
def test_forearm_within_2_cm(evaluation) -> None:
    forearm = evaluation.summary()["forearm"]
    assert forearm["detection_rate"] == 1.0
    assert forearm["median_mm"] <= 20.0 and forearm["p95_mm"] <= 20.0
    assert forearm["marker_crop_rate"] == 1.0  # every crop came from the HMD marker
    low, high = evaluation.summary()["distance_m"]
    assert low >= 0.55 and high <= 1.55


@pytest.mark.slow
def test_the_raised_arm_is_tracked(evaluation) -> None:
    tracking = evaluation.summary()["forearm_tracking"]
    assert tracking["frames"] == 8 and tracking["max_lift_m"] >= 0.1
    assert tracking["detection_rate"] >= 0.875
    assert tracking["median_mm"] <= 20.0 and tracking["p95_mm"] <= 20.0


@pytest.mark.slow
def test_no_detection_without_the_user(evaluation) -> None:
    assert evaluation.empty_views == 3 and evaluation.false_detections == 0


def test_the_crop_from_the_marker_holds_the_arm_resting_and_raised() -> None:
    scene = ForearmScene()
    try:
        place_facing_forearm(scene, np.random.default_rng(2), (0.8, 1.2), 30.0)
        assert people_in_frustum(scene, prefixes=("user", "hmd"))
        rotation, position = scene.marker_in_camera()
        crop = user_forearm_crop(make_transform(rotation, position))
        for lift in (0.0, 0.1, 0.2):
            scene.set_shoulder(shoulder_for_lift(scene, lift) if lift else 0.0)
            forearm = scene.forearm_in_camera()
            # the forearm's ends and its site, in the camera frame
            ends = transform_points(forearm, np.array([[-0.13, 0.0, -0.038], [0.0, 0.0, 0.0], [0.21, 0.0, -0.03]]))
            assert crop.contains(ends).all(), f"lift {lift} m"
        assert not crop.contains(np.array([[0.0, 0.0, 0.3], [position[0] + 0.6, position[1], position[2]]])).any()
    finally:
        scene.close()


def test_lifts_are_the_asked_chord() -> None:
    scene = ForearmScene()
    try:
        rest = scene.forearm_world()[:3, 3]
        for lift in (0.1, 0.2):
            scene.set_shoulder(shoulder_for_lift(scene, lift))
            moved = scene.forearm_world()[:3, 3]
            assert np.linalg.norm(moved - rest) == pytest.approx(lift, abs=1e-6)
            assert moved[2] > rest[2] + 0.5 * lift  # raised, not lowered
    finally:
        scene.close()
