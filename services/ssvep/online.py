"""The online decoder: chunks of raw EEG in, per-window scores and confident selections out.

Pure logic behind ``surrogate ssvep`` (no bus): check each chunk, filter it causally, slide the
window, decode every ``hop_s``, normalise against rest, and let :class:`DecisionRule` decide (with
one stimulus alone on offer, after the checks of :mod:`services.ssvep.single_stimulus`).

- Rest calibration: the first ``rest_calibration_s`` of decoded windows (the user is asked to rest;
  nothing is labelled) fit the per-class rest statistics (:mod:`services.ssvep.normalization`);
  no command is issued before. Median and MAD keep a few glances at a stimulus from moving them.
  With ``rest_refit_s`` they are refitted on the last ``rest_history_s`` of windows as the session
  goes on.
- Input problems are reported as reasons, never raised: a chunk with the wrong channels or sample
  rate, or non-finite samples, is dropped; a jump in ``first_sample`` or in the header sequence
  number resets filter, window and running vote (never decode across a gap); a new stimulus set
  empties the window so no window mixes two sets.
- Channels are matched by name, so the order in which a chunk lists them does not matter.
- ``etrca``: a calibrated ensemble TRCA (:mod:`services.ssvep.calibration`, file format in
  :mod:`services.ssvep.model_file`); the window is the model's length, and each class's template
  is read from the phase its stimulus has at the window's first sample (``ui/stimuli`` stamp and
  ``phase_rad``, via :class:`services.eeg.stimuli.StimulusTiming`). Rest normalisation and the
  rule are as for FBCCA, with :data:`services.ssvep.decision.ETRCA_DECISION` as its rule.
- ``etrca+fbcca``: the same model scores the newest 2.0, 1.75, 1.5, 1.25 and 1.0 s of each 2 s
  window (``hybrid_tails_s``), filter-bank CCA the whole window; the six rest z-scores per class
  are summed (:class:`services.ssvep.normalization.CombinedRest`) and the sum z-scored again.
  The short tails weigh the newest EEG (a fresh gaze), the long ones average more of it, and
  FBCCA's phase-free evidence is partly independent of the template match. Rule
  :data:`services.ssvep.decision.HYBRID_DECISION`; rest refitted every 5 s by default.
- ``tdca``, ``tdca+fbcca``: the same with a TDCA model (:mod:`services.ssvep.tdca`, ``surrogate
  ssvep calibrate --method tdca``) in place of ensemble TRCA; rules
  :data:`services.ssvep.decision.TDCA_DECISION` and :data:`services.ssvep.decision.TDCA_HYBRID_DECISION`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from services.eeg.stimuli import StimulusTiming
from services.ssvep.cca import CCA
from services.ssvep.decision import DecisionRule
from services.ssvep.fbcca import FilterBankCCA
from services.ssvep.filterbank import FilterBankDesign, StreamingFilterBank
from services.ssvep.model_file import ModelFileError, load_model, model_method
from services.ssvep.normalization import CombinedRest
from services.ssvep.online_config import (
    CALIBRATED_DECODERS,
    DEFAULT_REST_REFIT_S,
    HYBRID_DECODERS,
    ONLINE_DECODERS,
    TEMPLATE_DECODERS,
    OnlineDecoderConfig,
    calibration_method,
)
from services.ssvep.single_stimulus import offered_columns_z
from services.ssvep.templates import PhaseLockedTemplates
from services.ssvep.window import SlidingWindow


@dataclass(frozen=True)
class Chunk:
    """A chunk as it came off the wire: ``data`` (n_channels, n) [µV] in ``channel_names`` order."""

    data: np.ndarray
    channel_names: Sequence[str]
    sample_rate_hz: float
    first_sample: int
    seq: int
    stamp_s: float
    """Sim time of the first sample [s]."""


@dataclass(frozen=True)
class WindowResult:
    """One decoded window ending at ``end_time_s`` [s] (the time of its last sample)."""

    end_time_s: float
    set_id: int
    stimulus_ids: tuple[str, ...]
    frequencies_hz: tuple[float, ...]
    scores: np.ndarray
    normalized: np.ndarray | None
    """z-scores against rest, ``None`` while calibrating."""
    selected: int | None = None
    """Index into ``stimulus_ids`` of a confident selection made on this window."""


@dataclass
class StepResult:
    windows: list[WindowResult] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
    """Why a chunk was dropped or the window reset; the service logs these."""


class OnlineDecoder:
    """Stateful online SSVEP decoding; feed :meth:`push` every chunk and :meth:`set_stimuli` every set."""

    def __init__(self, cfg: OnlineDecoderConfig | None = None, model: PhaseLockedTemplates | None = None) -> None:
        """``model``: a fitted ensemble TRCA (``etrca``, ``etrca+fbcca``) or TDCA (``tdca``, ``tdca+fbcca``);
        else it is read from ``cfg.model_path``.

        Raises :class:`services.ssvep.model_file.ModelFileError` for a missing or mismatched model file."""
        cfg = cfg or OnlineDecoderConfig()
        self.templates: PhaseLockedTemplates | None = None
        if cfg.decoder in CALIBRATED_DECODERS:
            if model is None:
                if not cfg.model_path:
                    raise ValueError(
                        f"decoder {cfg.decoder!r} needs a model: pass --model PATH (from `surrogate ssvep calibrate`)"
                    )
                model, _ = load_model(cfg.model_path, cfg.frequencies_hz, cfg.sample_rate_hz, cfg.channel_names)
            elif tuple(model.frequencies_hz) != tuple(cfg.frequencies_hz) or model.sample_rate_hz != cfg.sample_rate_hz:
                raise ValueError(
                    f"calibrated model for {list(model.frequencies_hz)} Hz at {model.sample_rate_hz} Hz does not match "
                    f"the decoder's {list(cfg.frequencies_hz)} Hz at {cfg.sample_rate_hz} Hz"
                )
            if model_method(model) != calibration_method(cfg.decoder):
                source = repr(cfg.model_path) if cfg.model_path else "the model given"
                raise ModelFileError(
                    f"{source} holds a {model_method(model)} model; --decoder {cfg.decoder} needs one from "
                    f"`surrogate ssvep calibrate --method {calibration_method(cfg.decoder)}`"
                )
            self.templates = model
            cfg = replace(cfg, window_s=float(model.window_s))
        self.cfg = cfg
        c = self.cfg
        self.design = FilterBankDesign(sample_rate_hz=c.sample_rate_hz)
        self._filter = StreamingFilterBank(self.design, len(c.channel_names))
        self._window = SlidingWindow(self.design.n_bands, len(c.channel_names), round(c.window_s * c.sample_rate_hz))
        self._hop = max(1, round(c.hop_s * c.sample_rate_hz))
        self._settle = round(c.settle_s * c.sample_rate_hz)
        self.decoder: CCA | FilterBankCCA | None
        if c.decoder in TEMPLATE_DECODERS:
            self.decoder = None
        elif c.decoder in ("fbcca", *HYBRID_DECODERS):
            self.decoder = FilterBankCCA(c.frequencies_hz, c.sample_rate_hz, c.n_harmonics, squared=c.squared).fit()
        else:
            self.decoder = CCA(c.frequencies_hz, c.sample_rate_hz, c.n_harmonics).fit()
        self.rule = DecisionRule(c.decision)
        n_rest = max(20, int(c.rest_calibration_s / c.hop_s))
        refit = round(c.rest_refit_s / c.hop_s)
        self._tails = [round(c.window_s * c.sample_rate_hz)]
        if c.decoder in HYBRID_DECODERS:
            self._tails = sorted(
                {round(t * c.sample_rate_hz) for t in c.hybrid_tails_s if 0 < t <= c.window_s + 1e-9}, reverse=True
            )
            if not self._tails:
                raise ValueError(f"no hybrid_tails_s {c.hybrid_tails_s} fits the {c.window_s} s window")
        n_parts = (len(self._tails) if self.templates is not None else 0) + (self.decoder is not None)
        self.rest = CombinedRest(n_parts, n_rest, refit, max(n_rest, round(c.rest_history_s / c.hop_s)))
        self._next_first_sample: int | None = None
        self._next_seq: int | None = None
        self._to_settle = self._settle
        self._since_decode = 0
        self.set_id: int | None = None
        self.stimuli: tuple[StimulusTiming, ...] = ()
        self._columns: list[int] = []
        self.resets = 0
        self.dropped_chunks = 0

    # -- stimuli ---------------------------------------------------------------------------
    def set_stimuli(self, set_id: int, stimuli: Sequence[StimulusTiming]) -> list[str]:
        """A ``ui/stimuli`` message; returns problems to log. Re-sending the same set is a no-op."""
        problems: list[str] = []
        if set_id == self.set_id:
            return problems
        if self.set_id is not None and self._window.samples_seen:
            problems.append(f"stimulus set changed from {self.set_id} to {set_id} mid-window: window emptied")
        self.set_id = set_id
        self._clear_window()
        self.rule.reset(new_classes=True)
        kept, columns = [], []
        for s in stimuli:
            matches = [i for i, f in enumerate(self.cfg.frequencies_hz) if abs(f - s.frequency_hz) < 1e-6]
            if matches:
                kept.append(s)
                columns.append(matches[0])
            else:
                problems.append(
                    f"stimulus {s.stimulus_id!r} flickers at {s.frequency_hz} Hz, not a calibrated frequency "
                    f"{list(self.cfg.frequencies_hz)}: it cannot be selected"
                )
        self.stimuli, self._columns = tuple(kept), columns
        return problems

    # -- samples ---------------------------------------------------------------------------
    def push(self, chunk: Chunk) -> StepResult:
        result = StepResult()
        data = self._checked(chunk, result.problems)
        if data is None:
            self.dropped_chunks += 1
            return result
        n = data.shape[1]
        filtered = self._filter.push(data)
        if self._to_settle:
            skip = min(self._to_settle, n)
            self._to_settle -= skip
            filtered = filtered[..., skip:]
        # append hop by hop so a long chunk still yields every window
        start = 0
        offset = n - filtered.shape[-1]
        while start < filtered.shape[-1]:
            step = min(self._hop - self._since_decode, filtered.shape[-1] - start)
            self._window.append(filtered[..., start : start + step])
            start += step
            self._since_decode += step
            if self._since_decode >= self._hop:
                self._since_decode = 0
                if self._window.full:
                    end_time_s = chunk.stamp_s + (offset + start - 1) / self.cfg.sample_rate_hz
                    window = self._decode(end_time_s)
                    if window is not None:
                        result.windows.append(window)
        return result

    def _checked(self, chunk: Chunk, problems: list[str]) -> np.ndarray | None:
        c = self.cfg
        names = list(chunk.channel_names)
        if abs(chunk.sample_rate_hz - c.sample_rate_hz) > 1e-6:
            problems.append(
                f"chunk {chunk.seq}: sample rate {chunk.sample_rate_hz} Hz, expected {c.sample_rate_hz} Hz: dropped"
            )
            return None
        missing = [name for name in c.channel_names if name not in names]
        data = np.asarray(chunk.data, dtype=float)
        if missing or data.ndim != 2 or data.shape[0] != len(names):
            problems.append(
                f"chunk {chunk.seq}: channels {names} (data shape {data.shape}); expected {len(c.channel_names)} "
                f"channels {list(c.channel_names)}{f', missing {missing}' if missing else ''}: dropped"
            )
            return None
        if not np.all(np.isfinite(data)):
            problems.append(f"chunk {chunk.seq}: {int(np.sum(~np.isfinite(data)))} NaN or infinite samples: dropped")
            return None
        gap = []
        if self._next_first_sample is not None and chunk.first_sample != self._next_first_sample:
            gap.append(f"first_sample {chunk.first_sample}, expected {self._next_first_sample}")
        if self._next_seq is not None and chunk.seq != self._next_seq:
            gap.append(f"sequence number {chunk.seq}, expected {self._next_seq}")
        if gap:
            problems.append(f"gap in the EEG stream ({'; '.join(gap)}): filter and window reset")
            self._reset_stream()
        self._next_first_sample = chunk.first_sample + data.shape[1]
        self._next_seq = chunk.seq + 1
        # match channels by name: the decoder's order, whatever the chunk's
        order = [names.index(name) for name in c.channel_names]
        return data[order]

    def _reset_stream(self) -> None:
        self.resets += 1
        self._filter.reset()
        self._to_settle = self._settle
        self._clear_window()

    def _clear_window(self) -> None:
        self._window.clear()
        self._since_decode = 0
        self.rule.reset()

    def _decode(self, end_time_s: float) -> WindowResult | None:
        window = self._window.window()[None]
        parts = []
        if self.templates is not None:
            phases = self._start_phases(end_time_s, window.shape[-1])[None]
            parts.extend(self.templates.tail_decision_function(window, phases, self._tails)[0])
        if self.decoder is not None:
            parts.append(self.decoder.decision_function(window)[0])
        scores = parts[0]  # eTRCA correlations for the calibrated decoders, else (FB)CCA's
        z = self.rest.push(parts)
        if self.set_id is None:
            return None
        cols = self._columns
        normalized = None if z is None else z[cols]
        selected = None
        if z is not None and cols:  # one stimulus alone: idle references (and a stricter threshold if set)
            lone_z = self.cfg.single_stimulus_threshold_z
            threshold = self.rule.cfg.threshold_z if lone_z is None else lone_z
            seen = offered_columns_z(z, cols, threshold, self.rule.cfg.margin_z)
            selected = self.rule.update(seen, end_time_s)
        return WindowResult(
            end_time_s=end_time_s,
            set_id=self.set_id,
            stimulus_ids=tuple(s.stimulus_id for s in self.stimuli),
            frequencies_hz=tuple(s.frequency_hz for s in self.stimuli),
            scores=scores[cols],
            normalized=normalized,
            selected=selected,
        )

    def _start_phases(self, end_time_s: float, n_samples: int) -> np.ndarray:
        """Phase [rad] of each calibrated frequency's stimulus at the window's first sample (0 if not on offer)."""
        start_s = end_time_s - (n_samples - 1) / self.cfg.sample_rate_hz
        phases = np.zeros(len(self.cfg.frequencies_hz))
        for stimulus, column in zip(self.stimuli, self._columns, strict=True):
            phases[column] = stimulus.phase_rad(start_s)
        return phases

    @property
    def calibrated(self) -> bool:
        return self.rest.calibrated


__all__ = [  # the configuration lives in services.ssvep.online_config; importable from here as before
    "CALIBRATED_DECODERS",
    "DEFAULT_REST_REFIT_S",
    "HYBRID_DECODERS",
    "ONLINE_DECODERS",
    "TEMPLATE_DECODERS",
    "Chunk",
    "OnlineDecoder",
    "OnlineDecoderConfig",
    "StepResult",
    "WindowResult",
    "calibration_method",
]
