"""The human motion model fits on generated demonstrations, saves and loads as a versioned file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from services.motion import quaternions as Q
from services.motion.actions import ALL_ACTIONS, Action
from services.motion.demonstrations.generator import generate_demonstrations
from services.motion.human_model import HumanMotionModel
from services.motion.model_file import ModelFileError, load_model, save_model


@pytest.fixture(scope="module")
def model() -> HumanMotionModel:
    return HumanMotionModel().fit(generate_demonstrations(6, seed=5))


def test_model_follows_the_demonstrations_mean(model: HumanMotionModel) -> None:
    demos = [d for d in generate_demonstrations(6, seed=5) if d.action == Action("give", "left")]
    trajectory = model.trajectory(Action("give", "left"), sample_rate_hz=120.0)
    n = min(len(trajectory.time_s), *(len(d.time_s) for d in demos))
    mean_wrist = np.mean([d.wrist_m[:n] for d in demos], axis=0)
    assert np.max(np.linalg.norm(trajectory.wrist_m[:n] - mean_wrist, axis=1)) < 0.03  # m, human scale
    np.testing.assert_allclose(np.linalg.norm(trajectory.head_xyzw, axis=1), 1.0, atol=1e-12)
    assert set(model.gaze_chains_) == {"place", "give"}


def test_save_load_round_trip(model: HumanMotionModel, tmp_path: Path) -> None:
    path = save_model(tmp_path / "human.npz", model)
    again = load_model(path)
    for action in ALL_ACTIONS:
        a, b = model.trajectory(action), again.trajectory(action)
        np.testing.assert_array_equal(a.wrist_m, b.wrist_m)
        np.testing.assert_array_equal(Q.to_euler_ypr(a.torso_xyzw), Q.to_euler_ypr(b.torso_xyzw))
    rng_a, rng_b = np.random.default_rng(1), np.random.default_rng(1)
    assert model.gaze_chains_["give"].sample(2.0, rng_a) == again.gaze_chains_["give"].sample(2.0, rng_b)
    assert again.sources_ == ["generated"]


def test_a_wrong_version_or_a_truncated_file_is_a_clear_error(model: HumanMotionModel, tmp_path: Path) -> None:
    path = save_model(tmp_path / "human.npz", model)
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with pytest.raises(ModelFileError, match="truncated or corrupt"):
        load_model(truncated)
    with np.load(path) as f:
        arrays = {k: f[k] for k in f.files}
    arrays["version"] = np.array(99)
    np.savez(tmp_path / "future.npz", **arrays)
    with pytest.raises(ModelFileError, match="v99, expected 'surrogate-human-motion' v1"):
        load_model(tmp_path / "future.npz")
    del arrays["give_left/wrist/0/means"]
    arrays["version"] = np.array(1)
    np.savez(tmp_path / "holed.npz", **arrays)
    with pytest.raises(ModelFileError, match="lacks the field 'give_left/wrist/0/means'"):
        load_model(tmp_path / "holed.npz")
    with pytest.raises(ModelFileError, match="does not exist"):
        load_model(tmp_path / "nothing.npz")
    with pytest.raises(KeyError, match="no demonstrations of 'place_left'"):
        HumanMotionModel().fit(generate_demonstrations(2, 0, actions=(Action("give", "left"),))).trajectory(
            Action("place", "left")
        )
