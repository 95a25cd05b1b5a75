"""Ensemble TRCA and filter-bank CCA combined (``--decoder etrca+fbcca``): config, closed loop, idle."""

from __future__ import annotations

from pathlib import Path

import pytest
from pydantic import ValidationError
from ssvep_sessions import good_user_session, idle_stream

from services.ssvep.calibration import CalibrationConfig, calibrate
from services.ssvep.decision import HYBRID_DECISION
from services.ssvep.main import SsvepConfig
from services.ssvep.model_file import save_model
from services.ssvep.online import OnlineDecoder, OnlineDecoderConfig

FS = 256.0
CHANNELS = OnlineDecoderConfig().channel_names
HYBRID = OnlineDecoderConfig(decoder="etrca+fbcca", decision=HYBRID_DECISION, rest_refit_s=5.0)


def test_the_service_config_needs_a_model_and_takes_the_hybrid_defaults(tmp_path: Path) -> None:
    with pytest.raises(ValidationError, match="needs --model"):
        SsvepConfig.model_validate({"decoder": "etrca+fbcca"})
    path = tmp_path / "m.npz"
    save_model(path, calibrate(4, CalibrationConfig(preset="good", window_s=2.0)), CHANNELS, subject_seed=4)
    cfg = SsvepConfig.model_validate({"decoder": "etrca+fbcca", "model": str(path)})
    assert cfg.decision() == HYBRID_DECISION
    online = cfg.online()
    assert online.rest_refit_s == 5.0 and online.decoder == "etrca+fbcca"
    decoder = OnlineDecoder(online)
    assert decoder.cfg.window_s == 2.0  # the model's window
    # the plain decoders keep their first rest fit unless told otherwise
    assert SsvepConfig.model_validate({}).online().rest_refit_s == 0.0


def test_a_good_user_commands_within_2_5_s_with_the_hybrid_in_the_closed_loop(tmp_path: Path) -> None:
    figures = good_user_session(tmp_path, HYBRID, CalibrationConfig(window_s=2.0))
    assert figures["n_commands"] == 6
    assert figures["n_wrong"] == 0
    assert figures["recognised_within_2_5s"] >= 5 / 6


@pytest.mark.slow
def test_idle_streams_stay_within_the_false_activation_limit() -> None:
    """Unlike FBCCA at its default rule (no intent in a seeded 5 minutes, tests/test_ssvep_online.py),
    the hybrid trades some rest safety for speed: 0.1-0.2 false activations per minute of rest
    (closed loop 0.13/min on unseen subjects, 0.16/min over 25 idle minutes, docs/bci.md), so a
    5-minute idle stream sees one now and then. Over three idle users (15 minutes) the count must
    stay within the issue's 0.3 per minute."""
    intents = []
    for seed in (77, 78, 79):
        decoder = OnlineDecoder(HYBRID, model=calibrate(seed, CalibrationConfig(window_s=2.0)))
        intents += idle_stream(decoder, seed, 5.0).selections
        assert decoder.calibrated and decoder.rest.refits > 50
    assert len(intents) <= 0.3 * 15
