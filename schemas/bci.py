"""Brain-computer interface: EEG, stimuli on offer, what the user attends, SSVEP output."""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import Field, model_validator

from schemas.base import Message, Stamped

StimulusKind = Literal["object", "body_part", "direction", "stop", "action"]


class EegChunk(Stamped):
    """A block of raw EEG, ``data[channel][sample]`` in microvolts [µV].

    ``first_sample`` is the index of ``data[:, 0]`` since the stream began, so a consumer sees a
    gap (lost chunk) as a jump in it; ``header.stamp_ns`` is the sim time of the first sample.
    """

    sample_rate_hz: Annotated[float, Field(gt=0)]
    channel_names: Annotated[list[str], Field(min_length=1)]
    first_sample: Annotated[int, Field(ge=0)]
    data: list[list[float]]

    @model_validator(mode="after")
    def _check_shape(self) -> EegChunk:
        if len(self.data) != len(self.channel_names):
            raise ValueError(f"{len(self.channel_names)} channel names but {len(self.data)} rows of data")
        lengths = {len(row) for row in self.data}
        if len(lengths) > 1:
            raise ValueError(f"channel rows have different lengths {sorted(lengths)}")
        return self


class Stimulus(Message):
    """One flickering target in the HMD view and what selecting it means."""

    id: str
    frequency_hz: Annotated[float, Field(gt=0)]
    phase_rad: float = 0.0
    """Flicker phase [rad] at the sim time of the enclosing :class:`StimulusSet`'s
    ``header.stamp_ns``. Convention (``docs/bci.md``): at sim time ``t`` [s] the stimulus phase is
    ``theta(t) = 2*pi*frequency_hz*(t - stamp_s) + phase_rad`` and its luminance is
    ``0.5 * (1 + sin(theta(t)))`` (sampled sinusoidal stimulation), so phase zero falls at
    ``stamp_s - phase_rad / (2*pi*frequency_hz)`` (modulo one period). A republished set must keep
    ``theta`` continuous (same stamp, or ``phase_rad`` advanced to the new stamp). See
    :func:`stimulus_phase_rad`."""
    kind: StimulusKind
    target: str
    """What the selection refers to: an object id (``can``), a body part (``head``), a direction
    (``forward``/``left``/``right``), ``stop``."""
    label: str = ""
    region: list[float] = []
    """Where it is drawn in the view, ``[x, y, width, height]`` in pixels; empty: the UI places it."""


def stimulus_phase_rad(stimulus: Stimulus, set_stamp_ns: int, t_ns: int | float) -> float:
    """Flicker phase [rad, unwrapped] of ``stimulus`` at sim time ``t_ns`` [ns], for a stimulus
    published in a set stamped ``set_stamp_ns`` (the convention documented on ``phase_rad``)."""
    return 2.0 * math.pi * stimulus.frequency_hz * (float(t_ns) - float(set_stamp_ns)) * 1e-9 + stimulus.phase_rad


class StimulusSet(Stamped):
    """The stimuli on offer now. ``set_id`` changes whenever the set changes."""

    set_id: Annotated[int, Field(ge=0)]
    refresh_hz: Annotated[float, Field(gt=0)] = 60.0
    stimuli: list[Stimulus]

    @model_validator(mode="after")
    def _check_unique(self) -> StimulusSet:
        ids = [s.id for s in self.stimuli]
        if len(set(ids)) != len(ids):
            raise ValueError(f"stimulus ids repeat: {ids}")
        freqs = [s.frequency_hz for s in self.stimuli]
        if len(set(freqs)) != len(freqs):
            raise ValueError(f"stimulus frequencies repeat: {freqs}")
        return self


class CalibrationCue(Stamped):
    """The HMD cues the user during a calibration block: look at ``stimulus_id`` from now for
    ``duration_s`` (``""``: rest). ``trial`` counts cues from 0; the block is over when a cue with
    ``trial == n_trials`` and no stimulus arrives. The decoder fits its model from these cue times
    (never from the user's gaze, which a real person does not publish)."""

    set_id: Annotated[int, Field(ge=0)]
    trial: Annotated[int, Field(ge=0)]
    n_trials: Annotated[int, Field(ge=1)]
    stimulus_id: str = ""
    duration_s: Annotated[float, Field(ge=0)] = 0.0


class Attention(Stamped):
    """Ground truth for the BCI: which stimulus the simulated user looks at (``""``: none, resting)."""

    set_id: Annotated[int, Field(ge=0)]
    stimulus_id: str = ""
    frequency_hz: float = 0.0
    intention: str = ""
    """The scenario step this attention serves, e.g. ``select can``."""


class SsvepScores(Stamped):
    """Per-stimulus decoder scores for the window ending at ``header.stamp_ns``."""

    set_id: Annotated[int, Field(ge=0)]
    decoder: str
    window_s: Annotated[float, Field(gt=0)]
    stimulus_ids: list[str]
    frequencies_hz: list[float]
    scores: list[float]
    """Raw decoder scores (e.g. canonical correlations)."""
    normalized: list[float] = []
    """Per-class normalised scores (z-scores against rest), what the decision uses."""

    @model_validator(mode="after")
    def _check_columns(self) -> SsvepScores:
        n = len(self.stimulus_ids)
        if len(self.frequencies_hz) != n or len(self.scores) != n or (self.normalized and len(self.normalized) != n):
            raise ValueError("stimulus_ids, frequencies_hz, scores and normalized must have one entry each")
        return self


class Intent(Stamped):
    """A confident selection by the decoder: the user chose this stimulus."""

    set_id: Annotated[int, Field(ge=0)]
    stimulus_id: str
    frequency_hz: Annotated[float, Field(gt=0)]
    kind: StimulusKind
    target: str
    confidence: Annotated[float, Field(ge=0)]
    decoder: str = ""
