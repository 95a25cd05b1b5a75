"""``python -m services.motion.fit`` writes a model file, the demonstrations and the figures; a refit
from the written MCAP gives the same model."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from services.motion.actions import ALL_ACTIONS
from services.motion.fit import main
from services.motion.model_file import load_model


def test_fit_writes_everything_and_refits_from_its_own_recording(tmp_path: Path) -> None:
    assert main(["--trials", "2", "--seed", "4", "--out", str(tmp_path / "a")]) == 0
    for name in ("human_motion.npz", "demonstrations.mcap", "fig2_head_torso.png", "fig3_wrist.png"):
        assert (tmp_path / "a" / name).stat().st_size > 0, name
    mcap = tmp_path / "a" / "demonstrations.mcap"
    assert main(["--demonstrations", str(mcap), "--out", str(tmp_path / "b"), "--no-figures"]) == 0
    first, second = load_model(tmp_path / "a" / "human_motion.npz"), load_model(tmp_path / "b" / "human_motion.npz")
    for action in ALL_ACTIONS:
        np.testing.assert_allclose(first.trajectory(action).wrist_m, second.trajectory(action).wrist_m, atol=1e-9)
