"""The marker pipeline in the simulated room, against the scene's ground truth, noise model on:
the issue's target (HMD marker within 5 mm and 1° at 0.8-1.3 m) on a modest set of seeded views,
and no detection on views without the marker."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before the first `import mujoco` of the session

import numpy as np
import pytest

from services.camera.noise_config import CameraNoiseConfig
from services.vision.marker_evaluation import MarkerEvaluationConfig, evaluate_markers
from services.vision.marker_views import MarkerScene, place_facing_marker, place_without_marker


@pytest.fixture(scope="module")
def evaluation():
    return evaluate_markers(MarkerEvaluationConfig(views=16, empty_views=8, seed=11))


def test_hmd_marker_within_5_mm_and_1_degree(evaluation) -> None:
    summary = evaluation.summary()
    marker = summary["marker"]
    assert marker["detection_rate"] == 1.0
    assert marker["p95_mm"] <= 5.0 and marker["median_mm"] <= 5.0
    assert marker["p95_deg"] <= 1.0 and marker["median_deg"] <= 1.0
    assert marker["depth_refined_rate"] == 1.0
    # depth fusion is the lever: plain IPPE on the same noisy frames is several times worse
    assert summary["marker_pnp"]["median_mm"] > 3 * marker["median_mm"]
    low, high = summary["distance_m"]
    assert low >= 0.75 and high <= 1.35


def test_no_detection_without_the_marker(evaluation) -> None:
    assert evaluation.empty_views == 8 and evaluation.false_detections == 0


def test_the_covariance_covers_the_errors(evaluation) -> None:
    assert evaluation.summary()["marker"]["within_3_sigma_rate"] >= 0.9


def test_views_are_seeded_and_the_truth_is_the_marker_site() -> None:
    scene = MarkerScene()
    try:
        frames = []
        for _ in range(2):
            place_facing_marker(scene, np.random.default_rng(5), (0.8, 1.3), 30.0)
            frames.append(scene.render())
        assert np.array_equal(frames[0].rgb, frames[1].rgb)
        assert np.array_equal(frames[0].marker_position_m, frames[1].marker_position_m)
        view = frames[0]
        assert view.marker_visible and 0.75 < np.linalg.norm(view.marker_position_m) < 1.35
        # the rendered depth at the marker centre is the truth's z (noise-free render)
        centre = scene.intrinsics.matrix() @ view.marker_position_m
        u, v = np.round(centre[:2] / centre[2]).astype(int)
        assert view.depth[v, u] == pytest.approx(view.marker_position_m[2], abs=2e-3)
        place_without_marker(scene, np.random.default_rng(6))
        assert not scene.marker_in_frustum()
    finally:
        scene.close()


def test_marker_scene_needs_the_planar_base() -> None:
    from sim.scene import SceneConfig

    with pytest.raises(ValueError, match="needs base_mode='planar', got 'free'"):
        MarkerScene(scene=SceneConfig(base_mode="free"))


def test_noise_off_evaluation_is_deterministic_and_exact() -> None:
    cfg = MarkerEvaluationConfig(views=3, empty_views=0, seed=2, noise=CameraNoiseConfig(enabled=False))
    first, second = evaluate_markers(cfg).summary(), evaluate_markers(cfg).summary()
    assert first == second
    assert first["marker"]["p95_mm"] < 1.0


def test_camera_motion_of_a_turning_base_is_a_turn_about_optical_y() -> None:
    """The planar base turning left at ω about world z (up): the level camera turns at −ω about
    its optical y (down) and, being ahead of the turning axis, moves to its left (−x)."""
    import mujoco

    from services.camera.camera_motion import optical_camera_motion

    scene = MarkerScene()
    try:
        scene.set_pose((0.0, 0.0), 0.0, {})
        scene.data.qvel[:] = 0.0
        scene.data.qvel[scene.model.jnt_dofadr[scene.model.joint("base_yaw").id]] = 0.5
        mujoco.mj_forward(scene.model, scene.data)
        motion = optical_camera_motion(scene.model, scene.data)
        assert np.allclose(motion.angular_radps, [0.0, -0.5, 0.0], atol=1e-6)
        assert motion.linear_mps[0] < 0 and abs(motion.linear_mps[1]) < 1e-6
    finally:
        scene.close()
