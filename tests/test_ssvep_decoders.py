"""Decoder invariants: CCA/FBCCA pick a pure sinusoid at each stimulus frequency, scores do not
depend on channel order, harmonics avoid the mains line, TRCA needs and uses the stimulus phase."""

from __future__ import annotations

import numpy as np
import pytest

from services.eeg.stimuli import StimulusTiming
from services.eeg.subject import SubjectModel
from services.eeg.synthesizer import EegSynthesizer
from services.ssvep.arrays import DecoderInputError
from services.ssvep.cca import CCA
from services.ssvep.fbcca import FilterBankCCA
from services.ssvep.filterbank import FilterBankDesign, filter_continuous, subband_weights
from services.ssvep.itr import wolpaw_bits_per_selection, wolpaw_itr_bits_per_min
from services.ssvep.references import usable_harmonics
from services.ssvep.templates import fractional_slice, phase_offset_samples
from services.ssvep.trca import TRCA

FS = 256.0
FREQS = (6.0, 8.0, 9.0, 10.0)


def sinusoid_epoch(f: float, n: int = 512, phase: float = 0.3, noise: float = 0.1, seed: int = 0) -> np.ndarray:
    """One epoch (1, 8, n): the same sinusoid with channel gains, plus white noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / FS
    gains = rng.uniform(0.5, 1.5, size=8)[:, None]
    return (gains * np.sin(2 * np.pi * f * t + phase) + noise * rng.standard_normal((8, n)))[None]


@pytest.mark.parametrize("f", FREQS)
def test_cca_picks_a_pure_sinusoid_at_each_stimulus_frequency(f: float) -> None:
    rho = CCA(FREQS, FS).fit().decision_function(sinusoid_epoch(f))[0]
    assert int(np.argmax(rho)) == FREQS.index(f)
    assert rho[FREQS.index(f)] > 0.95
    assert np.delete(rho, FREQS.index(f)).max() < 0.5


@pytest.mark.parametrize("f", FREQS)
def test_fbcca_picks_a_pure_sinusoid_at_each_stimulus_frequency(f: float) -> None:
    x = filter_continuous(sinusoid_epoch(f, n=1024)[0], FilterBankDesign())[None, :, :, 512:]
    assert int(FilterBankCCA(FREQS, FS).fit().predict(x)[0]) == FREQS.index(f)


def test_chen_weights_and_squared_combination() -> None:
    w = subband_weights(5)
    np.testing.assert_allclose(w, np.arange(1, 6) ** -1.25 + 0.25)
    x = filter_continuous(sinusoid_epoch(8.0, n=1024)[0], FilterBankDesign())[None, :, :, 512:]
    squared = FilterBankCCA(FREQS, FS).fit().decision_function(x)
    linear = FilterBankCCA(FREQS, FS, squared=False).fit().decision_function(x)
    assert np.all(squared <= linear + 1e-12)  # rho in [0, 1]: rho**2 <= rho


def test_decisions_do_not_depend_on_channel_order() -> None:
    subject = SubjectModel.sample(21, "typical")
    synth = EegSynthesizer(subject, session_seed=2)
    stimuli = tuple(StimulusTiming(f"s{k}", f, 0.0) for k, f in enumerate(FREQS))
    synth.show_stimuli(stimuli, 0.0)
    for k in range(8):
        synth.attend(f"s{k % 4}", 3.0 * k)
    data = filter_continuous(synth.read(int(FS * 24)), FilterBankDesign())
    epochs = np.stack([data[:, :, int(FS * (3 * k + 0.5)) : int(FS * (3 * k + 2.5))] for k in range(8)])
    permutation = np.random.default_rng(0).permutation(8)
    for decoder in (CCA(FREQS, FS).fit(), FilterBankCCA(FREQS, FS).fit()):
        a = decoder.decision_function(epochs)
        b = decoder.decision_function(epochs[:, :, permutation])
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12)
    labels = np.arange(8) % 4
    trca = TRCA(FREQS, 1.0, FS).fit(epochs, labels)
    trca_permuted = TRCA(FREQS, 1.0, FS).fit(epochs[:, :, permutation], labels)
    test = epochs[:, :, :, : int(FS)]
    np.testing.assert_allclose(
        trca.decision_function(test), trca_permuted.decision_function(test[:, :, permutation]), atol=1e-8
    )


def test_harmonics_skip_the_mains_line_and_the_pass_band_edge() -> None:
    assert usable_harmonics(10.0, 5, upper_hz=80.0, line_hz=50.0) == (1, 2, 3, 4)
    assert usable_harmonics(10.0, 5, upper_hz=80.0, line_hz=None) == (1, 2, 3, 4, 5)
    assert usable_harmonics(6.0, 5, upper_hz=80.0) == (1, 2, 3, 4, 5)
    assert usable_harmonics(9.0, 10, upper_hz=40.0) == (1, 2, 3, 4)


def test_bad_shapes_are_named() -> None:
    with pytest.raises(DecoderInputError, match="expected X of shape"):
        CCA(FREQS).fit().decision_function(np.zeros((8, 512)))
    with pytest.raises(DecoderInputError, match="NaN"):
        CCA(FREQS).fit().decision_function(np.full((1, 8, 512), np.nan))
    with pytest.raises(DecoderInputError, match="5 filter-bank bands"):
        FilterBankCCA(FREQS).fit().decision_function(np.zeros((1, 2, 8, 512)))


def phase_locked_session(
    seed: int, trials_per_class: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[StimulusTiming, ...]]:
    """Filtered epochs (n, bands, 8, 3 s) starting 0.14 s after each gaze, labels, stimulus phases."""
    rng = np.random.default_rng(seed)
    subject = SubjectModel.sample(seed, "good")
    synth = EegSynthesizer(subject, session_seed=seed)
    stimuli = tuple(StimulusTiming(f"s{k}", f, float(rng.uniform(0, 1 / f))) for k, f in enumerate(FREQS))
    synth.show_stimuli(stimuli, 0.0)
    labels = rng.permutation(np.repeat(np.arange(4), trials_per_class))
    onsets = 2.0 + 4.3 * np.arange(len(labels)) + rng.uniform(0, 0.3, size=len(labels))
    for k, onset in zip(labels, onsets, strict=True):
        synth.attend(f"s{k}", onset)
        synth.attend(None, onset + 3.3)
    data = filter_continuous(synth.read(int(FS * (onsets[-1] + 4.0))), FilterBankDesign())
    starts = onsets + 0.14
    epochs = np.stack([data[:, :, round(t * FS) : round(t * FS) + int(3 * FS)] for t in starts])
    phases = np.stack([2 * np.pi * s.frequency_hz * (starts - s.zero_phase_time_s) for s in stimuli], axis=1)
    return epochs, labels, phases, stimuli


def test_trca_needs_the_stimulus_phase_and_uses_it() -> None:
    """With templates aligned to the stimulus phase TRCA works at 1 s; ignoring the phase of
    continuously flickering stimuli makes it near chance (the pitfall in FACTS)."""
    x, y, phases, _ = phase_locked_session(31, 10)
    cal, test = slice(0, 24), slice(24, 40)
    trca = TRCA(FREQS, 1.0, FS, ensemble=True).fit(x[cal], y[cal], phases[cal])
    window = x[test, :, :, : int(FS)]
    locked = np.mean(trca.predict(window, phases[test]) == y[test])
    unlocked = np.mean(TRCA(FREQS, 1.0, FS).fit(x[cal], y[cal]).predict(window) == y[test])
    assert locked >= 0.85
    assert unlocked <= 0.6


def test_trca_drops_an_artefact_laden_calibration_epoch() -> None:
    x, y, phases, _ = phase_locked_session(32, 8)
    cal, test = slice(0, 24), slice(24, 32)
    spoiled = x[cal].copy()
    spoiled[0] += 200.0 * np.random.default_rng(0).standard_normal(spoiled[0].shape)
    robust = TRCA(FREQS, 1.0, FS).fit(spoiled, y[cal], phases[cal])
    assert 0 in robust.rejected_trials_
    window = x[test, :, :, : int(FS)]
    naive = TRCA(FREQS, 1.0, FS, max_power_ratio=np.inf).fit(spoiled, y[cal], phases[cal])
    assert np.mean(robust.predict(window, phases[test]) == y[test]) >= np.mean(
        naive.predict(window, phases[test]) == y[test]
    )


def test_trca_input_errors_are_named() -> None:
    x = np.zeros((4, 5, 8, 400))
    with pytest.raises(DecoderInputError, match="no calibration epochs for classes"):
        TRCA(FREQS, 1.0).fit(x, np.array([0, 0, 1, 1]))
    with pytest.raises(DecoderInputError, match="samples to align"):
        TRCA(FREQS, 1.5).fit(x, np.array([0, 1, 2, 3]))


@pytest.mark.parametrize("ensemble", [True, False])
def test_trca_tails_match_a_direct_computation_and_the_whole_window(ensemble: bool) -> None:
    """Tail scores from cumulative sums equal the correlation of each window tail with the
    matching stretch of its phase-aligned template, computed directly; the whole-window tail is
    decision_function."""
    x, y, phases, _ = phase_locked_session(33, 4)
    trca = TRCA(FREQS, 1.5, FS, ensemble=ensemble).fit(x[:12], y[:12], phases[:12])
    n = trca.window_samples
    window, start = x[12:14, :, :, :n], phases[12:14]
    tails = trca.tail_decision_function(window, start, (n, 320, 256))
    np.testing.assert_allclose(tails[:, 0], trca.decision_function(window, start), atol=1e-12)
    for j, t in ((1, 320), (2, 256)):
        direct = np.zeros((2, 4))
        for i in range(2):
            for m in range(trca.n_bands):
                for k, f in enumerate(FREQS):
                    offset = phase_offset_samples(start[i, k], f, FS)
                    template = fractional_slice(trca.templates_[m, k], offset, n)[:, n - t :]
                    w = trca.filters_[m] if ensemble else trca.filters_[m, k][None]
                    a, b = w @ window[i, m, :, n - t :], w @ template
                    a = a - a.mean(axis=1, keepdims=True)
                    b = b - b.mean(axis=1, keepdims=True)
                    direct[i, k] += trca.weights_[m] * np.sum(a * b) / np.sqrt(np.sum(a * a) * np.sum(b * b))
        np.testing.assert_allclose(tails[:, j], direct, atol=1e-9)
    assert np.argmax(tails[0, 2]) == y[12] and np.argmax(tails[1, 2]) == y[13]
    with pytest.raises(DecoderInputError, match="tails must be"):
        trca.tail_decision_function(window, start, (n + 1,))


def test_wolpaw_itr() -> None:
    assert wolpaw_bits_per_selection(1.0, 4) == pytest.approx(2.0)
    assert wolpaw_bits_per_selection(0.25, 4) == 0.0
    assert wolpaw_bits_per_selection(0.9, 4) == pytest.approx(2 + 0.9 * np.log2(0.9) + 0.1 * np.log2(0.1 / 3))
    assert wolpaw_itr_bits_per_min(1.0, 4, 1.0, 0.5) == pytest.approx(80.0)
    with pytest.raises(ValueError, match="accuracy"):
        wolpaw_bits_per_selection(1.2, 4)


def test_folded_templates_equal_plain_ones_on_a_periodic_response_and_are_less_noisy() -> None:
    """Folding averages a template over the epochs' later stimulus periods too: on a noise-free
    periodic response it changes nothing; with noise it brings the template closer to the truth."""
    rng = np.random.default_rng(5)
    n_samples = 4 * int(FS)
    t = np.arange(n_samples) / FS
    clean = np.stack(
        [np.sin(2 * np.pi * f * t) + 0.4 * np.sin(4 * np.pi * f * t + 0.3) for f in FREQS]
    )  # (4 classes, n): zero phase at sample 0, periodic in each class's frequency
    topography = np.linspace(1.0, 0.3, 8)[:, None]
    y = np.repeat(np.arange(4), 6)
    epochs_clean = np.stack([np.repeat((topography * clean[k])[None], 5, axis=0) for k in y])
    noisy = epochs_clean + rng.normal(0.0, 2.0, size=epochs_clean.shape)
    length = TRCA(FREQS, 1.0, FS).template_samples()
    truth = np.stack([epochs_clean[y == k][0, :, :, :length] for k in range(4)], axis=1)
    plain_clean = TRCA(FREQS, 1.0, FS).fit(epochs_clean, y)
    fold_clean = TRCA(FREQS, 1.0, FS, fold_periods=True).fit(epochs_clean, y)
    np.testing.assert_allclose(fold_clean.templates_, plain_clean.templates_, atol=0.02)  # interpolation only
    plain = TRCA(FREQS, 1.0, FS).fit(noisy, y)
    folded = TRCA(FREQS, 1.0, FS, fold_periods=True).fit(noisy, y)
    error_plain = np.sqrt(np.mean((plain.templates_ - truth) ** 2))
    error_folded = np.sqrt(np.mean((folded.templates_ - truth) ** 2))
    assert error_folded < 0.5 * error_plain


def test_a_refit_or_a_switch_to_single_trca_does_not_reuse_stale_projected_templates() -> None:
    xa, ya, pa, _ = phase_locked_session(34, 3)
    xb, yb, pb, _ = phase_locked_session(35, 3)
    trca = TRCA(FREQS, 1.0, FS).fit(xa, ya, pa)
    window, start = xb[:2, :, :, : trca.window_samples], pb[:2]
    before = trca.decision_function(window, start)  # fills the cache
    trca.fit(xb[2:], yb[2:], pb[2:])
    fresh = TRCA(FREQS, 1.0, FS).fit(xb[2:], yb[2:], pb[2:])
    after = trca.decision_function(window, start)
    np.testing.assert_allclose(after, fresh.decision_function(window, start))
    assert not np.allclose(after, before)
    trca.ensemble = fresh.ensemble = False
    np.testing.assert_allclose(trca.decision_function(window, start), fresh.decision_function(window, start))
