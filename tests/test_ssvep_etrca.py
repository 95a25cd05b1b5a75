"""Calibrated ensemble TRCA online: the model file, its errors, commands in the closed loop, and the idle test."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError
from ssvep_sessions import good_user_session, idle_stream

from services.ssvep.calibration import CalibrationConfig, calibrate
from services.ssvep.decision import ETRCA_DECISION
from services.ssvep.main import SsvepConfig
from services.ssvep.model_file import ModelFileError, load_model, save_model
from services.ssvep.online import OnlineDecoder, OnlineDecoderConfig

FS = 256.0
CHANNELS = OnlineDecoderConfig().channel_names
ETRCA = OnlineDecoderConfig(decoder="etrca", decision=ETRCA_DECISION)


@pytest.fixture(scope="module")
def model_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("etrca") / "subject4.npz"
    save_model(path, calibrate(4, CalibrationConfig(preset="good")), CHANNELS, subject_seed=4, preset="good")
    return path


def test_the_model_file_round_trips(model_file: Path) -> None:
    model, provenance = load_model(model_file, (6.0, 8.0, 9.0, 10.0), FS, CHANNELS)
    fresh = calibrate(4, CalibrationConfig(preset="good"))
    assert provenance["subject_seed"] == 4 and provenance["preset"] == "good"
    assert model.window_s == fresh.window_s and model.frequencies_hz == tuple(fresh.frequencies_hz)
    x = np.random.default_rng(0).normal(size=(2, 5, 8, model.window_samples))
    phases = np.random.default_rng(1).uniform(0, 2 * np.pi, size=(2, 4))
    np.testing.assert_allclose(model.decision_function(x, phases), fresh.decision_function(x, phases))


def test_a_missing_corrupt_or_mismatched_model_is_a_clear_error(model_file: Path, tmp_path: Path) -> None:
    with pytest.raises(ModelFileError, match="does not exist"):
        load_model(tmp_path / "none.npz")
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(ModelFileError, match="not a readable"):
        load_model(tmp_path / "bad.npz")
    with pytest.raises(ModelFileError, match="calibrated for"):
        load_model(model_file, (6.0, 7.5, 9.0, 10.0))
    with pytest.raises(ModelFileError, match="calibrated at"):
        load_model(model_file, sample_rate_hz=250.0)
    with pytest.raises(ModelFileError, match="channels"):
        load_model(model_file, channel_names=CHANNELS[::-1])
    with np.load(model_file) as f:
        fields = {k: f[k] for k in f.files if k != "filters"}
    np.savez(tmp_path / "partial.npz", **fields)
    with pytest.raises(ModelFileError, match="lacks"):
        load_model(tmp_path / "partial.npz")
    with pytest.raises(ValueError, match="needs a model"):
        OnlineDecoder(ETRCA)
    with pytest.raises(ValidationError, match="does not exist"):
        SsvepConfig.model_validate({"decoder": "etrca", "model": str(tmp_path / "none.npz")})
    assert SsvepConfig.model_validate({"decoder": "etrca", "model": str(model_file)}).decision() == ETRCA_DECISION


def test_a_good_user_commands_within_2_5_s_with_etrca_in_the_closed_loop(tmp_path: Path) -> None:
    figures = good_user_session(tmp_path, ETRCA)
    assert figures["n_commands"] == 6
    assert figures["n_wrong"] == 0
    assert figures["recognised_within_2_5s"] >= 5 / 6


def test_an_idle_stream_produces_no_etrca_intent_over_five_minutes() -> None:
    """Seeded typical user (calibrated in their own session) at rest for 5 min after the rest calibration."""
    model = calibrate(77)
    decoder = OnlineDecoder(ETRCA, model=model)
    idle = idle_stream(decoder, 77, 5.0)
    assert decoder.calibrated and decoder.cfg.window_s == model.window_s
    assert idle.decoded >= 300 / decoder.cfg.hop_s - 2
    assert idle.selections == []
