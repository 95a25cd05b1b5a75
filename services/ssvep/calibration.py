"""The cued calibration block for the template decoders (ensemble TRCA, TDCA), as a real BCI runs it
before the online session.

The user is cued to look at each stimulus in turn (``trials_per_class`` per stimulus, shuffled);
the system knows the cue times, the cue labels and the stimulus phases, never the gaze arrival.
Each trial: a cue at ``t_cue``; the gaze arrives after a human gaze shift (0.5 ± 0.1 s, drawn per
trial, unknown to the decoder); the epoch used for fitting starts at ``t_cue + allowance_s``
(default 1.0 s, covering the slowest gaze shifts plus the visual latency) and lasts
``epoch_s`` (default 4 s; templates use its first ``window_s`` + one period, the spatial filters all of it); then the user rests
1-2 s. With the default 4 s epochs a trial takes ~4.5 s of gaze plus 1-2 s rest: 6 trials × 4 classes ≈ 2.6 min.
4 s epochs match the offline evaluation (:mod:`services.experiments.bci_offline`, 4.36 s), whose accuracy is
the reference; the epoch length was not tuned (see docs/bci.md).

The session is synthesised with its own ``session_seed`` (different noise, alpha and artefacts
from the online session); the subject (phase, topography, SNR) is the same person.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.eeg.session import Trial, synthesize_session
from services.eeg.stimuli import StimulusTiming
from services.eeg.subject import SubjectModel
from services.eeg.synthesizer import EegSynthesizer
from services.ssvep.filterbank import FilterBankDesign, filter_continuous
from services.ssvep.tdca import TDCA
from services.ssvep.templates import PhaseLockedTemplates
from services.ssvep.trca import TRCA

CALIBRATION_METHODS = ("etrca", "tdca")
CALIBRATION_SESSION_OFFSET = 7_000_000
"""Calibration session seed = subject seed + this, so it never equals an online session seed."""


@dataclass(frozen=True)
class CalibrationConfig:
    method: str = "etrca"
    """``etrca`` (ensemble TRCA, :mod:`services.ssvep.trca`) or ``tdca`` (:mod:`services.ssvep.tdca`)."""
    preset: str = "typical"
    trials_per_class: int = 6
    window_s: float = 1.5
    """Window length the model will classify online [s]."""
    allowance_s: float = 1.0
    """Cue to epoch start [s]: gaze shift plus visual latency."""
    epoch_s: float = 4.0
    """Epoch length used for fitting [s], from ``allowance_s`` after the cue; at least ``window_s + 0.5``."""
    rest_before_s: float = 10.0
    fold_periods: bool = True
    """Average each template over every stimulus period the 4 s epochs hold (see
    :class:`services.ssvep.trca.TRCA`); ``False`` gives Nakanishi's plain mean of the epochs."""
    frequencies_hz: tuple[float, ...] = (6.0, 8.0, 9.0, 10.0)
    sample_rate_hz: float = 256.0

    def __post_init__(self) -> None:
        if self.method not in CALIBRATION_METHODS:
            raise ValueError(f"unknown calibration method {self.method!r}; choose one of {list(CALIBRATION_METHODS)}")


def calibrate(
    subject_seed: int, cfg: CalibrationConfig | None = None, session_seed: int | None = None
) -> PhaseLockedTemplates:
    """Synthesise the cued calibration block of subject ``subject_seed`` and fit ensemble TRCA or TDCA (``cfg.method``)."""
    cfg = cfg or CalibrationConfig()
    fs = cfg.sample_rate_hz
    session = subject_seed + CALIBRATION_SESSION_OFFSET if session_seed is None else session_seed
    rng = np.random.default_rng([session, 0xCA1B])
    subject = SubjectModel.sample(subject_seed, cfg.preset)
    synth = EegSynthesizer(subject, session_seed=session, sample_rate_hz=fs)
    stimuli = tuple(StimulusTiming(f"s{k}", f, float(rng.uniform(0, 1 / f))) for k, f in enumerate(cfg.frequencies_hz))
    epoch_s = max(cfg.epoch_s, cfg.window_s + 0.5)
    order = rng.permutation(np.repeat(np.arange(len(stimuli)), cfg.trials_per_class))
    cues, trials, t = [], [], cfg.rest_before_s
    for k in order:
        t += float(rng.uniform(1.0, 2.0))
        shift = float(np.clip(rng.normal(0.5, 0.1), 0.2, 0.85))
        cues.append(t)
        trials.append(Trial(int(k), t + shift, cfg.allowance_s + epoch_s - shift))
        t += cfg.allowance_s + epoch_s
    recording = synthesize_session(synth, stimuli, trials, end_s=t + 2.0)
    filtered = filter_continuous(recording.data, FilterBankDesign(sample_rate_hz=fs))
    n = round(epoch_s * fs)
    starts = np.array(cues) + cfg.allowance_s
    idx = [recording.sample_at(s) for s in starts]
    epochs = np.stack([filtered[:, :, i : i + n] for i in idx])
    start_times = [recording.start_time_s + i / fs for i in idx]  # the sample actually taken
    phases = np.stack([[s.phase_rad(t0) for s in stimuli] for t0 in start_times])
    model: PhaseLockedTemplates
    if cfg.method == "tdca":
        model = TDCA(cfg.frequencies_hz, cfg.window_s, fs, fold_periods=cfg.fold_periods)
    else:
        model = TRCA(cfg.frequencies_hz, cfg.window_s, fs, ensemble=True, fold_periods=cfg.fold_periods)
    return model.fit(epochs, order, phases)
