"""The forearm template: recorded from the simulator on the arm's surface, in the forearm's frame,
and saved in a versioned file that refuses other versions and formats."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
import pytest

from services.vision.forearm.point_cloud import transform_points
from services.vision.forearm.template import (
    TEMPLATE_FORMAT,
    TEMPLATE_VERSION,
    ForearmTemplate,
    TemplateError,
    load_template,
)
from services.vision.forearm.template_recording import TemplateRecordingConfig, distance_to_geom, record_template
from services.vision.forearm.views import ForearmScene


@pytest.fixture(scope="module")
def recorded():
    scene = ForearmScene()
    try:
        yield scene, record_template(scene)
    finally:
        scene.close()


def test_template_points_lie_on_the_arm_surface(recorded) -> None:
    scene, template = recorded
    world = transform_points(scene.forearm_world(), template.points_m)
    model = scene.model
    arm = [g for g in range(model.ngeom) if model.geom(g).name.startswith("user_r_")]
    nearest = np.min([np.abs(distance_to_geom(world, model, scene.data, g)) for g in arm], axis=0)
    # the merged cloud is averaged in 3 mm voxels: within a few millimetres of a surface
    assert np.percentile(nearest, 99) < 0.005
    assert len(template.points_m) > 2000


def test_template_is_in_the_forearm_frame_and_spans_elbow_to_hand(recorded) -> None:
    _, template = recorded
    x = template.points_m[:, 0]
    # the forearm frame's x runs along the forearm: elbow end (< −0.13 m) to the hand's tip (> 0.2 m)
    assert x.min() < -0.13 and x.max() > 0.2
    # the origin is on the forearm's top surface (mid forearm, away from the upper arm and hand):
    # nothing there lies above it, and the capsule (radius 3.8 cm) reaches 7.6 cm below
    on_forearm = np.abs(x) < 0.06
    z = template.points_m[on_forearm, 2]
    assert z.max() == pytest.approx(0.0, abs=0.004) and z.min() > -0.08


def test_template_normals_point_out_of_the_forearm(recorded) -> None:
    _, template = recorded
    on_forearm = np.abs(template.points_m[:, 0]) < 0.06
    axis_to_point = template.points_m[on_forearm] - np.array([0.0, 0.0, -0.038])
    axis_to_point[:, 0] = 0.0  # radial direction from the capsule's axis
    outward = np.einsum("ij,ij->i", axis_to_point, template.normals[on_forearm])
    assert np.mean(outward > 0) > 0.97
    assert np.allclose(np.linalg.norm(template.normals, axis=1), 1.0, atol=1e-6)


def test_forearm_and_hand_only_leaves_out_the_upper_arm() -> None:
    scene = ForearmScene()
    try:
        template = record_template(scene, TemplateRecordingConfig(viewpoints=((1.0, -30.0),), upper_arm_m=0.0))
    finally:
        scene.close()
    assert template.points_m[:, 2].max() < 0.01  # nothing rises above the forearm: no upper arm


def test_save_and_load_round_trip(recorded, tmp_path) -> None:
    _, template = recorded
    path = template.save(tmp_path / "forearm.npz")
    loaded = load_template(path)
    assert np.array_equal(loaded.points_m, template.points_m)
    assert np.array_equal(loaded.normals, template.normals)
    assert loaded.metadata == template.metadata


def _write(path, **arrays) -> None:
    with path.open("wb") as handle:
        np.savez(handle, **arrays)


def test_a_wrong_version_is_refused_with_what_to_do(tmp_path) -> None:
    path = tmp_path / "old.npz"
    points = np.zeros((20, 3))
    _write(path, format=np.array(TEMPLATE_FORMAT), version=np.array(TEMPLATE_VERSION + 1), points_m=points)
    with pytest.raises(TemplateError, match=rf"version {TEMPLATE_VERSION + 1}.*reads version {TEMPLATE_VERSION}"):
        load_template(path)


def test_other_files_are_refused(tmp_path) -> None:
    other = tmp_path / "other.npz"
    _write(other, points=np.zeros((3, 3)))
    with pytest.raises(TemplateError, match="not a forearm template"):
        load_template(other)
    with pytest.raises(TemplateError, match="no forearm template at"):
        load_template(tmp_path / "missing.npz")
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"not a zip")
    with pytest.raises(TemplateError, match=r"not a readable \.npz"):
        load_template(garbage)


def test_bad_template_arrays_are_refused() -> None:
    with pytest.raises(TemplateError, match=r"shape \(N >= 10, 3\)"):
        ForearmTemplate(np.zeros((5, 3)), np.zeros((5, 3)))
    with pytest.raises(TemplateError, match="normals must match"):
        ForearmTemplate(np.zeros((20, 3)), np.zeros((20, 2)))
    with pytest.raises(TemplateError, match="finite"):
        ForearmTemplate(np.full((20, 3), np.nan), np.zeros((20, 3)))
