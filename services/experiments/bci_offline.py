"""Offline SSVEP evaluation: accuracy and Wolpaw ITR against window length, per decoder and SNR
preset, over seeded synthetic subjects that no decoder setting was tuned on.

Per subject, one continuous session is synthesised (all four stimuli flickering throughout, each
with its own phase): 2 min of rest (unlabelled; for the per-class z-scores of CCA/FBCCA), then
``calibration_trials`` cued trials per class (labelled; for TRCA only), then ``test_trials`` cued
trials per class in shuffled order. The stream is filtered causally as online. A window starts
``latency_offset_s`` after the gaze arrives (the visual latency, as in Chen 2015 and Nakanishi 2018)
and the ITR counts ``window + 0.5 s`` per selection (gaze shift).

Decoders: ``cca`` (standard CCA, raw argmax), ``fbcca`` (filter-bank CCA, argmax of per-class
rest z-scores), ``trca`` and ``etrca`` (filter-bank TRCA / ensemble TRCA with phase-locked
templates, the plain mean of the calibration epochs as Nakanishi 2018), ``tdca`` (Liu 2021, templates
folded over the stimulus periods, as it is calibrated for online use). ``ablation`` also reports
``cca_z``, ``fbcca_raw`` and ``etrca_folded`` (ensemble TRCA with folded templates, the fair
comparison for ``tdca``).
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field

import numpy as np

from services.eeg.session import Recording, cued_trial_schedule, synthesize_session
from services.eeg.stimuli import StimulusTiming
from services.eeg.subject import SubjectModel
from services.eeg.synthesizer import EegSynthesizer
from services.ssvep.cca import CCA
from services.ssvep.fbcca import FilterBankCCA
from services.ssvep.filterbank import FilterBankDesign, filter_continuous
from services.ssvep.itr import wolpaw_itr_bits_per_min
from services.ssvep.normalization import RestNormalizer
from services.ssvep.tdca import TDCA
from services.ssvep.templates import PhaseLockedTemplates
from services.ssvep.trca import TRCA

FREQUENCIES_HZ: tuple[float, ...] = (6.0, 8.0, 9.0, 10.0)
DECODERS: tuple[str, ...] = ("cca", "fbcca", "trca", "etrca", "tdca")
ABLATIONS: tuple[str, ...] = ("cca_z", "fbcca_raw", "etrca_folded")
PRESETS: tuple[str, ...] = ("weak", "typical", "good")
WINDOWS_S: tuple[float, ...] = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0)
FIRST_EVALUATION_SEED = 1000
"""Evaluation subjects are seeds 1000, 1001, ...; development used seeds below 100."""


@dataclass(frozen=True)
class OfflineConfig:
    presets: tuple[str, ...] = PRESETS
    windows_s: tuple[float, ...] = WINDOWS_S
    n_subjects: int = 10
    first_seed: int = FIRST_EVALUATION_SEED
    rest_s: float = 120.0
    rest_hop_s: float = 1.0
    calibration_trials: int = 6
    test_trials: int = 12
    latency_offset_s: float = 0.14
    gaze_shift_s: float = 0.5
    sample_rate_hz: float = 256.0
    jobs: int = 1
    frequencies_hz: tuple[float, ...] = field(default=FREQUENCIES_HZ)


def _phases_at(stimuli: tuple[StimulusTiming, ...], t_s: np.ndarray) -> np.ndarray:
    """Phase of every stimulus at times ``t_s``, shape (n_times, n_stimuli) [rad]."""
    return np.stack([2 * np.pi * s.frequency_hz * (t_s - s.zero_phase_time_s) for s in stimuli], axis=1)


def _epochs(filtered: np.ndarray, recording: Recording, starts_s: np.ndarray, n_samples: int) -> np.ndarray:
    """Windows of ``filtered`` (n_bands, n_ch, N) starting at ``starts_s``: (n, n_bands, n_ch, n_samples)."""
    idx = [recording.sample_at(t) for t in starts_s]
    return np.stack([filtered[:, :, i : i + n_samples] for i in idx])


def evaluate_subject(seed: int, preset_name: str, cfg: OfflineConfig) -> dict[str, dict[str, int]]:
    """Correct decisions per decoder and window for one subject: ``{decoder: {window: n_correct}}``
    plus ``{"n_trials": {window: n}}``."""
    fs = cfg.sample_rate_hz
    subject = SubjectModel.sample(seed, preset_name)
    rng = np.random.default_rng([seed, 0xE7A1])
    synth = EegSynthesizer(subject, session_seed=seed, sample_rate_hz=fs)
    stimuli = tuple(StimulusTiming(f"s{k}", f, float(rng.uniform(0, 1 / f))) for k, f in enumerate(cfg.frequencies_hz))
    n_classes = len(stimuli)
    calibration = cued_trial_schedule(n_classes, cfg.calibration_trials, rng, start_s=cfg.rest_s)
    test = cued_trial_schedule(n_classes, cfg.test_trials, rng, start_s=calibration[-1].onset_s + 5.0)
    recording = synthesize_session(synth, stimuli, calibration + test, end_s=test[-1].onset_s + 6.0)
    design = FilterBankDesign(sample_rate_hz=fs)
    filtered = filter_continuous(recording.data, design)

    rest_starts = np.arange(2.0, cfg.rest_s - max(cfg.windows_s) - 0.5, cfg.rest_hop_s)
    calib_starts = np.array([t.onset_s + cfg.latency_offset_s for t in calibration])
    calib_labels = np.array([t.stimulus_index for t in calibration])
    test_starts = np.array([t.onset_s + cfg.latency_offset_s for t in test])
    test_labels = np.array([t.stimulus_index for t in test])
    test_phases = _phases_at(stimuli, test_starts)

    # calibration epochs run from the window start to the end of the cue
    calibration_samples = int((calibration[0].duration_s - cfg.latency_offset_s) * fs)
    cca = CCA(cfg.frequencies_hz, fs).fit()
    fbcca = FilterBankCCA(cfg.frequencies_hz, fs).fit()
    correct: dict[str, dict[str, int]] = {name: {} for name in (*DECODERS, *ABLATIONS)}
    counts: dict[str, int] = {}
    for window_s in cfg.windows_s:
        key = f"{window_s:.1f}"
        n = round(window_s * fs)
        rest = _epochs(filtered, recording, rest_starts, n)
        x_test = _epochs(filtered, recording, test_starts, n)
        counts[key] = len(test_labels)
        for name, decoder in (("cca", cca), ("fbcca", fbcca)):
            raw = decoder.decision_function(x_test)
            z = RestNormalizer().fit(decoder.decision_function(rest)).transform(raw)
            hits_raw = int(np.sum(np.argmax(raw, axis=1) == test_labels))
            hits_z = int(np.sum(np.argmax(z, axis=1) == test_labels))
            if name == "cca":
                correct["cca"][key], correct["cca_z"][key] = hits_raw, hits_z
            else:
                correct["fbcca"][key], correct["fbcca_raw"][key] = hits_z, hits_raw
        x_cal = _epochs(filtered, recording, calib_starts, calibration_samples)
        templates: dict[str, PhaseLockedTemplates] = {
            "trca": TRCA(cfg.frequencies_hz, window_s, fs, ensemble=False),
            "etrca": TRCA(cfg.frequencies_hz, window_s, fs, ensemble=True),
            "etrca_folded": TRCA(cfg.frequencies_hz, window_s, fs, ensemble=True, fold_periods=True),
            "tdca": TDCA(cfg.frequencies_hz, window_s, fs),
        }
        for name, model in templates.items():
            model.fit(x_cal, calib_labels, _phases_at(stimuli, calib_starts))
            predicted = model.predict(x_test, test_phases)
            correct[name][key] = int(np.sum(predicted == test_labels))
    correct["n_trials"] = counts
    return correct


def _evaluate_job(args: tuple[int, str, OfflineConfig]) -> tuple[int, str, dict[str, dict[str, int]]]:
    seed, preset_name, cfg = args
    return seed, preset_name, evaluate_subject(seed, preset_name, cfg)


def run_offline(cfg: OfflineConfig) -> dict[str, object]:
    """``{"offline": {decoder: {preset: {window: {...}}}}, "ablation": {...}, "config": {...}}``.

    Per cell: ``accuracy`` (mean over subjects), ``accuracy_sd``, ``itr_bits_per_min`` (mean over
    subjects of each subject's ITR), ``n_subjects``, ``n_trials`` (per subject).
    """
    jobs = [(cfg.first_seed + i, p, cfg) for p in cfg.presets for i in range(cfg.n_subjects)]
    if cfg.jobs > 1:
        with ProcessPoolExecutor(cfg.jobs) as pool:
            results = list(pool.map(_evaluate_job, jobs))
    else:
        results = [_evaluate_job(job) for job in jobs]
    n_classes = len(cfg.frequencies_hz)
    tables: dict[str, dict[str, dict[str, dict[str, float]]]] = {}
    for name in (*DECODERS, *ABLATIONS):
        tables[name] = {}
        for preset_name in cfg.presets:
            per_subject = [r for _, p, r in results if p == preset_name]
            cells = {}
            for window_s in cfg.windows_s:
                key = f"{window_s:.1f}"
                acc = np.array([r[name][key] / r["n_trials"][key] for r in per_subject])
                itr = np.array([wolpaw_itr_bits_per_min(a, n_classes, window_s, cfg.gaze_shift_s) for a in acc])
                cells[key] = {
                    "accuracy": float(acc.mean()),
                    "accuracy_sd": float(acc.std()),
                    "itr_bits_per_min": float(itr.mean()),
                    "n_subjects": len(per_subject),
                    "n_trials": int(per_subject[0]["n_trials"][key]),
                }
            tables[name][preset_name] = cells
    config = asdict(cfg)
    config.pop("jobs")
    return {
        "offline": {name: tables[name] for name in DECODERS},
        "ablation": {name: tables[name] for name in ABLATIONS},
        "config": config,
    }


def format_table(offline: dict[str, dict[str, dict[str, dict[str, float]]]]) -> str:
    """Readable table: one row per decoder and preset, accuracy % / ITR per window."""
    decoders = list(offline)
    presets = list(next(iter(offline.values())))
    windows = list(next(iter(next(iter(offline.values())).values())))
    head = f"{'decoder':<10}{'preset':<9}" + "".join(f"{w + ' s':>13}" for w in windows)
    lines = ["accuracy % / ITR bits/min (mean over subjects)", head, "-" * len(head)]
    for d in decoders:
        for p in presets:
            cells = offline[d][p]
            row = "".join(f"{100 * cells[w]['accuracy']:>6.1f}/{cells[w]['itr_bits_per_min']:<6.1f}" for w in windows)
            lines.append(f"{d:<10}{p:<9}{row}")
    return "\n".join(lines)
