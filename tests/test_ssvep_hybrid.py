"""Ensemble TRCA and filter-bank CCA combined (``--decoder etrca+fbcca``): config, closed loop, idle."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest
from pydantic import ValidationError

from services.eeg.stimuli import StimulusTiming
from services.eeg.subject import SubjectModel
from services.eeg.synthesizer import EegSynthesizer
from services.experiments.bci_closed_loop import ClosedLoopConfig, run_subject
from services.ssvep.calibration import CalibrationConfig, calibrate
from services.ssvep.decision import HYBRID_DECISION
from services.ssvep.main import SsvepConfig
from services.ssvep.online import Chunk, OnlineDecoder, OnlineDecoderConfig
from services.ssvep.trca_model import save_model
from tests.test_ssvep_etrca import SCENARIO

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
    scenario = tmp_path / "short.yaml"
    scenario.write_text(SCENARIO)
    cfg = replace(
        ClosedLoopConfig(),
        scenario=str(scenario),
        preset="good",
        decoder=HYBRID,
        calibration=CalibrationConfig(window_s=2.0),
    )
    figures = run_subject(4, cfg)
    assert figures["n_commands"] == 6
    assert figures["n_wrong"] == 0
    assert figures["recognised_within_2_5s"] >= 5 / 6


def _idle_intents(seed: int, minutes: float) -> tuple[list[float], OnlineDecoder]:
    """Intents from a seeded typical user (calibrated in their own session) resting ``minutes``
    after the rest calibration, rest statistics refitted every 5 s as by default."""
    decoder = OnlineDecoder(HYBRID, model=calibrate(seed, CalibrationConfig(window_s=2.0)))
    stimuli = tuple(StimulusTiming(f"s{k}", f, 0.013 * k) for k, f in enumerate((6.0, 8.0, 9.0, 10.0)))
    subject = SubjectModel.sample(seed, "typical")
    synth = EegSynthesizer(subject, session_seed=seed)
    synth.show_stimuli(stimuli, 0.0)
    decoder.set_stimuli(1, stimuli)
    selections, seq = [], 0
    while synth.next_sample / FS < decoder.cfg.rest_calibration_s + 2.0 + 60.0 * minutes:
        first = synth.next_sample
        result = decoder.push(Chunk(synth.read(64), subject.channel_names, FS, first, seq, first / FS))
        seq += 1
        assert result.problems == []
        selections += [w.end_time_s for w in result.windows if w.selected is not None]
    return selections, decoder


@pytest.mark.slow
def test_idle_streams_stay_within_the_false_activation_limit() -> None:
    """Unlike FBCCA at its default rule (no intent in a seeded 5 minutes, tests/test_ssvep_online.py),
    the hybrid trades some rest safety for speed: 0.1-0.2 false activations per minute of rest
    (closed loop 0.13/min on unseen subjects, 0.16/min over 25 idle minutes, docs/bci.md), so a
    5-minute idle stream sees one now and then. Over three idle users (15 minutes) the count must
    stay within the issue's 0.3 per minute."""
    intents = []
    for seed in (77, 78, 79):
        selections, decoder = _idle_intents(seed, 5.0)
        assert decoder.calibrated and decoder.rest.refits > 50
        intents += selections
    assert len(intents) <= 0.3 * 15
