"""The learned can model: back-projection onto the can, determinism, the versioned file."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from pathlib import Path

import cv2
import numpy as np
import pytest

from services.vision.textured.can_views import render_views, seeded_viewpoints
from services.vision.textured.features import extract, make_sift
from services.vision.textured.model import (
    MODEL_FORMAT_VERSION,
    ModelFileError,
    build_can_model,
    load_can_model,
    surface_points,
)
from sim import layout as L


def test_back_projected_keypoints_lie_on_the_side_and_reproject_onto_their_pixels() -> None:
    view = next(render_views(seeded_viewpoints(1, seed=3, distance_m=(0.5, 0.5))))
    keypoints = extract(make_sift(), cv2.cvtColor(view.rgb, cv2.COLOR_RGB2GRAY))
    points = surface_points(view, keypoints.pixels, L.CAN_RADIUS, L.CAN_HEIGHT)
    kept = np.all(np.isfinite(points), axis=1)
    assert kept.sum() >= 20, "too few keypoints on the can's side"
    assert np.allclose(np.hypot(points[kept, 0], points[kept, 1]), L.CAN_RADIUS)
    assert np.all(np.abs(points[kept, 2]) < L.CAN_HEIGHT / 2)
    # can frame -> camera -> pixel: the point must come back to its keypoint (exact depth)
    camera = (points[kept] - view.position_can_camera) @ view.rotation_can_camera
    k = view.intrinsics
    pixels = camera[:, :2] / camera[:, 2:3] * [k.fx, k.fy] + [k.cx, k.cy]
    error = np.linalg.norm(pixels - keypoints.pixels[kept], axis=1)
    assert np.median(error) < 0.3 and error.max() < 1.0, f"reprojection error {error.max():.2f} px"


def test_the_model_is_deterministic_for_a_seed_and_differs_for_another() -> None:
    a, b = build_can_model(n_views=4, seed=1), build_can_model(n_views=4, seed=1)
    c = build_can_model(n_views=4, seed=2)
    assert np.array_equal(a.descriptors, b.descriptors) and np.array_equal(a.points_can, b.points_can)
    assert a.descriptors.shape != c.descriptors.shape or not np.array_equal(a.descriptors, c.descriptors)
    assert np.all(a.feature_sizes_m > 0) and np.all(a.feature_sizes_m < 2 * L.CAN_HEIGHT)  # sizes on the can [m]


def test_save_and_load_round_trip(tmp_path: Path) -> None:
    model = build_can_model(n_views=3, seed=0)
    loaded = load_can_model(model.save(tmp_path / "sub" / "can.npz"))
    assert np.array_equal(loaded.descriptors, model.descriptors)
    assert np.array_equal(loaded.points_can, model.points_can)
    assert np.array_equal(loaded.feature_sizes_m, model.feature_sizes_m)
    assert np.array_equal(loaded.label_rgb, model.label_rgb)
    assert (loaded.object_id, loaded.radius_m, loaded.n_views) == (model.object_id, model.radius_m, 3)


def test_a_missing_file_names_the_command_that_builds_it(tmp_path: Path) -> None:
    with pytest.raises(ModelFileError, match=r"no can model at .*python -m services.vision.textured.model --out"):
        load_can_model(tmp_path / "absent.npz")


def test_a_file_of_another_version_is_refused(tmp_path: Path) -> None:
    path = build_can_model(n_views=2, seed=0).save(tmp_path / "can.npz")
    with np.load(path) as z:
        fields = dict(z)
    fields["format_version"] = np.int64(MODEL_FORMAT_VERSION + 1)
    np.savez(path, **fields)
    with pytest.raises(
        ModelFileError, match=rf"format version {MODEL_FORMAT_VERSION + 1}, expected {MODEL_FORMAT_VERSION}"
    ):
        load_can_model(path)


def test_a_file_without_a_field_or_of_another_kind_is_refused(tmp_path: Path) -> None:
    path = build_can_model(n_views=2, seed=0).save(tmp_path / "can.npz")
    with np.load(path) as z:
        fields = {k: v for k, v in z.items() if k != "points_can"}
    np.savez(path, **fields)
    with pytest.raises(ModelFileError, match=r"lacks the fields \['points_can'\]"):
        load_can_model(path)
    (tmp_path / "text.npz").write_text("not a zip")
    with pytest.raises(ModelFileError, match="is not a can model"):
        load_can_model(tmp_path / "text.npz")
