"""TDCA (``services.ssvep.tdca``): the fast tail scoring against the definition, accuracy on
synthetic EEG, the model file, and ``--decoder tdca+fbcca`` in the closed loop and at rest."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError
from ssvep_sessions import good_user_session, idle_stream

from services.experiments.bci_offline import OfflineConfig, evaluate_subject
from services.ssvep.arrays import DecoderInputError
from services.ssvep.calibration import CalibrationConfig, calibrate
from services.ssvep.decision import TDCA_HYBRID_DECISION
from services.ssvep.main import SsvepConfig
from services.ssvep.model_file import ModelFileError, load_model, model_method, save_model
from services.ssvep.online import OnlineDecoder, OnlineDecoderConfig
from services.ssvep.tdca import TDCA, delay_embed, orthonormal_references
from services.ssvep.templates import fractional_slice

FS = 256.0
CHANNELS = OnlineDecoderConfig().channel_names
TDCA_HYBRID = OnlineDecoderConfig(decoder="tdca+fbcca", decision=TDCA_HYBRID_DECISION, rest_refit_s=5.0)
TDCA_2S = CalibrationConfig(method="tdca", window_s=2.0)


@pytest.fixture(scope="module")
def model() -> TDCA:
    fitted = calibrate(4, replace(TDCA_2S, preset="good"))
    assert isinstance(fitted, TDCA)
    return fitted


def direct_scores(model: TDCA, x: np.ndarray, phases: np.ndarray, tail: int) -> np.ndarray:
    """Liu et al.'s score written out: per band, the cosine similarity of ``[W'X~, W'X~ P]`` and
    ``[W'T~, W'T~ P]`` over the newest ``tail`` samples, weighted over bands (one window)."""
    offsets = model._template_offsets(x[None], phases[None])[0]
    out = np.zeros(len(model.frequencies_hz))
    for k, f in enumerate(model.frequencies_hz):
        for m in range(model.n_bands):
            w = model.filters_[m]
            z = (w.T @ delay_embed(x[m], model.n_delays))[:, -(tail - model.n_delays + 1) :]
            template = fractional_slice(model.templates_[m, k], offsets[k], x.shape[-1])
            b = (w.T @ delay_embed(template, model.n_delays))[:, -z.shape[1] :]
            q = orthonormal_references(f, model.n_harmonics, z.shape[1], FS)
            a_vec = np.concatenate([z, z @ q @ q.T], axis=1).ravel()
            b_vec = np.concatenate([b, b @ q @ q.T], axis=1).ravel()
            out[k] += model.weights_[m] * a_vec @ b_vec / np.sqrt((a_vec @ a_vec) * (b_vec @ b_vec))
    return out


def test_delay_embedding_stacks_shifted_copies() -> None:
    x = np.arange(12.0).reshape(2, 6)
    e = delay_embed(x, 3)
    assert e.shape == (6, 4)
    np.testing.assert_array_equal(e[:2], x[:, 0:4])
    np.testing.assert_array_equal(e[4:], x[:, 2:6])


def test_tail_scores_equal_the_definition(model: TDCA) -> None:
    rng = np.random.default_rng(3)
    x = rng.normal(size=(2, 5, 8, model.window_samples))
    phases = rng.uniform(0, 2 * np.pi, size=(2, 4))
    tails = [512, 448, 384, 320, 256]
    fast = model.tail_decision_function(x, phases, tails)
    for i in range(2):
        for j, tail in enumerate(tails):
            np.testing.assert_allclose(fast[i, j], direct_scores(model, x[i], phases[i], tail), atol=1e-10)
    np.testing.assert_allclose(model.decision_function(x, phases), fast[:, 0])
    with pytest.raises(DecoderInputError, match="longest first"):
        model.tail_decision_function(x, phases, [256, 512])
    with pytest.raises(DecoderInputError, match="tails must be between"):
        model.tail_decision_function(x, phases, [3])


def test_tdca_is_more_accurate_than_etrca_on_short_windows() -> None:
    """The reason it is there: at 0.5 s, over 4 development subjects (typical preset, 48 test trials
    each), TDCA is right more often than ensemble TRCA fitted on the same 6 calibration trials per
    class with the same folded templates."""
    cfg = replace(OfflineConfig(), windows_s=(0.5,))
    hits = {"tdca": 0, "etrca_folded": 0}
    for seed in (0, 1, 2, 3):
        counts = evaluate_subject(seed, "typical", cfg)
        for name in hits:
            hits[name] += counts[name]["0.5"]
    assert hits["tdca"] > hits["etrca_folded"]
    assert hits["tdca"] / (4 * 48) >= 0.7


def test_the_model_file_round_trips_and_names_its_method(model: TDCA, tmp_path: Path) -> None:
    path = save_model(tmp_path / "tdca.npz", model, CHANNELS, subject_seed=4)
    loaded, provenance = load_model(path, (6.0, 8.0, 9.0, 10.0), FS, CHANNELS)
    assert isinstance(loaded, TDCA) and model_method(loaded) == "tdca" and provenance["subject_seed"] == 4
    x = np.random.default_rng(0).normal(size=(2, 5, 8, model.window_samples))
    phases = np.random.default_rng(1).uniform(0, 2 * np.pi, size=(2, 4))
    np.testing.assert_allclose(loaded.decision_function(x, phases), model.decision_function(x, phases))
    with np.load(path) as f:
        fields = {k: f[k] for k in f.files if k != "n_delays"}
    np.savez(tmp_path / "partial.npz", **fields)
    with pytest.raises(ModelFileError, match="lacks"):
        load_model(tmp_path / "partial.npz")
    # a model of one method is refused by the decoders of the other, naming the method to calibrate
    etrca_path = save_model(tmp_path / "etrca.npz", calibrate(4, CalibrationConfig(window_s=2.0)), CHANNELS)
    with pytest.raises(ModelFileError, match="--method tdca"):
        OnlineDecoder(replace(TDCA_HYBRID, model_path=str(etrca_path)))
    with pytest.raises(ModelFileError, match="--method etrca"):
        OnlineDecoder(OnlineDecoderConfig(decoder="etrca+fbcca"), model=model)
    with pytest.raises(ValidationError, match="--method tdca"):
        SsvepConfig.model_validate({"decoder": "tdca+fbcca", "model": str(etrca_path)})
    cfg = SsvepConfig.model_validate({"decoder": "tdca+fbcca", "model": str(path)})
    assert cfg.decision() == TDCA_HYBRID_DECISION and cfg.online().rest_refit_s == 5.0


def test_bad_parameters_are_refused() -> None:
    with pytest.raises(ValueError, match="n_delays"):
        TDCA((6.0, 8.0), 1.0, n_delays=0)
    with pytest.raises(ValueError, match="unknown calibration method"):
        CalibrationConfig(method="cca")


def test_a_good_user_commands_within_2_5_s_with_tdca_fbcca_in_the_closed_loop(tmp_path: Path) -> None:
    figures = good_user_session(tmp_path, TDCA_HYBRID, TDCA_2S)
    assert figures["n_commands"] == 6
    assert figures["n_wrong"] == 0
    assert figures["recognised_within_2_5s"] >= 5 / 6


@pytest.mark.slow
def test_idle_streams_stay_within_the_false_activation_limit() -> None:
    """As the eTRCA hybrid's test (tests/test_ssvep_hybrid.py): three idle users, 15 minutes of rest,
    at most the issue's 0.3 false activations per minute."""
    intents = []
    for seed in (77, 78, 79):
        decoder = OnlineDecoder(TDCA_HYBRID, model=calibrate(seed, TDCA_2S))
        intents += idle_stream(decoder, seed, 5.0).selections
        assert decoder.calibrated and decoder.rest.refits > 50
    assert len(intents) <= 0.3 * 15
