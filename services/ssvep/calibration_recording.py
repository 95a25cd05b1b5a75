"""Fit the template decoders from a recorded calibration block (``surrogate ssvep calibrate --from FILE``).

The block is whatever was recorded while ``surrogate cue-block`` cued the user: ``bci/eeg`` from
any source (the synthesizer, or an amplifier through ``surrogate eeg --source lsl``),
``ui/stimuli`` (the calibration set, with the phases) and ``ui/cue``. Only the cue times are used,
never ``user/attention``: a real person does not publish their gaze. Each cued trial gives one
epoch from ``cue + allowance_s`` for ``epoch_s``, cut from the causally filtered whole recording as
the in-process calibration does (:func:`services.ssvep.calibration.calibrate`), with each stimulus's
phase at the epoch's first sample. Trials cut short by the end of the recording or overlapping a
gap in the EEG are left out, with their reason.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from schemas.bci import CalibrationCue, StimulusSet
from schemas.registry import split_namespace, topic
from services.eeg.stimuli import timings_from_set
from services.export.eeg_events import read_eeg_recording
from services.replay.source import read_messages, recorded_namespace
from services.ssvep.calibration import CalibrationConfig
from services.ssvep.filterbank import FilterBankDesign, filter_continuous
from services.ssvep.tdca import TDCA
from services.ssvep.templates import PhaseLockedTemplates
from services.ssvep.trca import TRCA


class CalibrationRecordingError(ValueError):
    """The recording cannot calibrate: no cues, unknown stimuli, missing channels."""


@dataclass
class FitReport:
    trials: int = 0
    left_out: list[str] = field(default_factory=list)
    per_class: dict[float, int] = field(default_factory=dict)


def _cues_and_sets(path: Path) -> tuple[list[CalibrationCue], dict[int, StimulusSet]]:
    namespace = recorded_namespace(path)
    cue_key, stimuli_key = topic("ui/cue").name, topic("ui/stimuli").name
    cues: list[CalibrationCue] = []
    sets: dict[int, StimulusSet] = {}
    for record in read_messages(path):
        if record.invalid:
            continue
        name = split_namespace(record.key, namespace)
        if name == cue_key:
            cues.append(CalibrationCue.model_validate_json(record.data))
        elif name == stimuli_key:
            offer = StimulusSet.model_validate_json(record.data)
            sets.setdefault(offer.set_id, offer)  # the first: a re-send keeps the phase
    return sorted(cues, key=lambda c: c.header.stamp_ns), sets


def fit_from_recording(
    path: Path, cfg: CalibrationConfig, channel_names: tuple[str, ...]
) -> tuple[PhaseLockedTemplates, FitReport]:
    """Fit ``cfg.method`` (etrca or tdca) from the calibration block recorded in ``path``."""
    eeg = read_eeg_recording(path)
    cues, sets = _cues_and_sets(path)
    cued = [c for c in cues if c.stimulus_id]
    if not cued:
        raise CalibrationRecordingError(f"{path} holds no {topic('ui/cue').name} cues: record a `surrogate cue-block`")
    missing = [c for c in channel_names if c not in eeg.channel_names]
    if missing:
        raise CalibrationRecordingError(f"{path}: the EEG lacks channels {missing}; it has {list(eeg.channel_names)}")
    if abs(eeg.sample_rate_hz - cfg.sample_rate_hz) > 1e-6:
        raise CalibrationRecordingError(f"{path}: EEG at {eeg.sample_rate_hz} Hz, expected {cfg.sample_rate_hz} Hz")
    fs = eeg.sample_rate_hz
    data = eeg.data[[eeg.channel_names.index(c) for c in channel_names]]
    filtered = filter_continuous(data, FilterBankDesign(sample_rate_hz=fs))
    gap_mask = np.zeros(data.shape[1], dtype=bool)
    for event in eeg.events:
        if event.text == "EEG gap" and event.duration_s:
            i = round((event.time_s - eeg.start_s) * fs)
            gap_mask[max(0, i) : i + round(event.duration_s * fs)] = True
    epoch_s = max(cfg.epoch_s, cfg.window_s + 0.5)
    n = round(epoch_s * fs)
    epochs, labels, phases, report = [], [], [], FitReport()
    for cue in cued:
        offer = sets.get(cue.set_id)
        if offer is None:
            raise CalibrationRecordingError(
                f"{path}: cue {cue.trial} refers to stimulus set {cue.set_id}, never offered"
            )
        timings = {t.stimulus_id: t for t in timings_from_set(offer)}
        by_class = []
        for f in cfg.frequencies_hz:
            match = [t for t in timings.values() if abs(t.frequency_hz - f) < 1e-6]
            if not match:
                raise CalibrationRecordingError(f"{path}: set {offer.set_id} has no stimulus at {f} Hz")
            by_class.append(match[0])
        timing = timings.get(cue.stimulus_id)
        if timing is None:
            raise CalibrationRecordingError(
                f"{path}: cue {cue.trial} names {cue.stimulus_id!r}, not in set {offer.set_id}"
            )
        i = round((cue.header.stamp_ns * 1e-9 + cfg.allowance_s - eeg.start_s) * fs)
        if i < 0 or i + n > data.shape[1]:
            report.left_out.append(f"trial {cue.trial}: epoch outside the recorded EEG")
            continue
        if gap_mask[i : i + n].any():
            report.left_out.append(f"trial {cue.trial}: epoch overlaps a gap in the EEG")
            continue
        t0 = eeg.start_s + i / fs
        epochs.append(filtered[:, :, i : i + n])
        labels.append(
            cfg.frequencies_hz.index(next(f for f in cfg.frequencies_hz if abs(f - timing.frequency_hz) < 1e-6))
        )
        phases.append([t.phase_rad(t0) for t in by_class])
        report.per_class[timing.frequency_hz] = report.per_class.get(timing.frequency_hz, 0) + 1
    report.trials = len(epochs)
    short = [f for f in cfg.frequencies_hz if report.per_class.get(f, 0) < 2]
    if short:
        raise CalibrationRecordingError(f"{path}: fewer than 2 usable trials for {short} Hz ({report.left_out})")
    model: PhaseLockedTemplates
    if cfg.method == "tdca":
        model = TDCA(cfg.frequencies_hz, cfg.window_s, fs, fold_periods=cfg.fold_periods)
    else:
        model = TRCA(cfg.frequencies_hz, cfg.window_s, fs, ensemble=True, fold_periods=cfg.fold_periods)
    return model.fit(np.stack(epochs), np.array(labels), np.array(phases)), report


def calibrate_from_main(recording: str, cfg: CalibrationConfig, out: str, channel_names: tuple[str, ...]) -> int:
    """``surrogate ssvep calibrate --from FILE``: fit, save, say what was used; 2 with the reason on error."""
    import sys

    from services.export.eeg_events import NoEeg
    from services.replay.source import RecordingError
    from services.ssvep.model_file import save_model

    try:
        model, report = fit_from_recording(Path(recording), cfg, channel_names)
    except (CalibrationRecordingError, NoEeg, RecordingError, OSError) as exc:
        print(f"surrogate ssvep calibrate: {exc}", file=sys.stderr)
        return 2
    path = save_model(out, model, channel_names, recording=str(recording), trials=report.trials)
    left_out = f"; left out: {'; '.join(report.left_out)}" if report.left_out else ""
    print(
        f"{cfg.method} model from {recording}: {report.trials} trials "
        f"({', '.join(f'{f:g} Hz: {k}' for f, k in sorted(report.per_class.items()))}), window {cfg.window_s} s, "
        f"{len(model.rejected_trials_)} epochs rejected{left_out}; written to {path}"
    )
    return 0
