"""A recording's EEG as one array and its BCI events as timed texts, ready for EEG formats.

EEG: every ``bci/eeg`` chunk, placed by ``first_sample`` (so a gap stays where it was); samples of
a gap are zero and the gap is an event ``EEG gap`` with its duration. The recording starts at the
sim time of the first chunk's first sample (``start_s``). Events are the stimulus sets (on change),
attention (on change; evaluation-only ground truth) and intents, at their header's sim time.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from schemas.bci import Attention, EegChunk, Intent, StimulusSet
from schemas.registry import split_namespace, topic
from services.replay.source import read_messages, recorded_namespace

EEG_KEY = topic("bci/eeg").name
EVENT_KEYS = (topic("ui/stimuli").name, topic("user/attention").name, topic("bci/intent").name)


class NoEeg(ValueError):
    """The recording holds no usable EEG."""


@dataclass(frozen=True)
class Event:
    time_s: float
    """Sim time [s]."""
    duration_s: float | None
    text: str


@dataclass(frozen=True)
class EegRecording:
    data: np.ndarray
    """(n_channels, n_samples) [µV], zeros in gaps."""
    channel_names: tuple[str, ...]
    sample_rate_hz: float
    start_s: float
    """Sim time of ``data[:, 0]`` [s]."""
    start_wall_ns: int
    """Wall-clock receive time of the first chunk [ns since the Unix epoch]."""
    events: tuple[Event, ...]
    skipped_chunks: int = 0
    """Chunks left out: another channel list or rate than the first chunk's, or overlapping."""


def event_text(message: StimulusSet | Attention | Intent) -> str:
    if isinstance(message, StimulusSet):
        offered = ", ".join(f"{s.id} {s.frequency_hz:g} Hz" for s in message.stimuli)
        return f"stimuli set {message.set_id}: {offered}" if offered else f"stimuli set {message.set_id}: none"
    if isinstance(message, Attention):
        return f"attend {message.stimulus_id}" if message.stimulus_id else "attend none"
    return f"intent {message.stimulus_id} ({message.kind} {message.target}) z {message.confidence:.1f}"


def _events(messages: Iterable[StimulusSet | Attention | Intent]) -> list[Event]:
    events, last_set, last_attended = [], None, None
    for msg in sorted(messages, key=lambda m: m.header.stamp_ns):
        if isinstance(msg, StimulusSet):
            if msg.set_id == last_set:
                continue
            last_set = msg.set_id
        elif isinstance(msg, Attention):
            if msg.stimulus_id == last_attended:
                continue
            last_attended = msg.stimulus_id
        events.append(Event(msg.header.stamp_ns * 1e-9, None, event_text(msg)))
    return events


def assemble(chunks: list[EegChunk], events: list[Event], start_wall_ns: int = 0) -> EegRecording:
    """Place ``chunks`` by ``first_sample`` into one array; add an event per gap."""
    if not chunks:
        raise NoEeg("no bci/eeg chunks in the recording")
    chunks = sorted(chunks, key=lambda c: c.first_sample)
    first = chunks[0]
    names, fs = tuple(first.channel_names), first.sample_rate_hz
    start_sample, start_s = first.first_sample, first.header.stamp_ns * 1e-9
    kept, skipped, end = [], 0, start_sample
    for chunk in chunks:
        if tuple(chunk.channel_names) != names or chunk.sample_rate_hz != fs or chunk.first_sample < end:
            skipped += 1
            continue
        kept.append(chunk)
        end = chunk.first_sample + len(chunk.data[0])
    data = np.zeros((len(names), end - start_sample))
    gaps, expected = [], start_sample
    for chunk in kept:
        if chunk.first_sample > expected:
            gaps.append(
                Event(start_s + (expected - start_sample) / fs, (chunk.first_sample - expected) / fs, "EEG gap")
            )
        i = chunk.first_sample - start_sample
        data[:, i : i + len(chunk.data[0])] = chunk.data
        expected = chunk.first_sample + len(chunk.data[0])
    all_events = tuple(sorted([*events, *gaps], key=lambda e: e.time_s))
    return EegRecording(data, names, fs, start_s, start_wall_ns, all_events, skipped)


def read_eeg_recording(path: Path) -> EegRecording:
    """The EEG and events of the MCAP recording ``path``."""
    namespace = recorded_namespace(path)
    chunks: list[EegChunk] = []
    messages: list[StimulusSet | Attention | Intent] = []
    start_wall_ns: int | None = None
    models: dict[str, type[StimulusSet | Attention | Intent]] = {
        EVENT_KEYS[0]: StimulusSet,
        EVENT_KEYS[1]: Attention,
        EVENT_KEYS[2]: Intent,
    }
    for record in read_messages(path):
        if record.invalid:
            continue
        name = split_namespace(record.key, namespace)
        if name == EEG_KEY:
            chunks.append(EegChunk.model_validate_json(record.data))
            if start_wall_ns is None:
                start_wall_ns = record.log_time_ns
        elif name in models:
            messages.append(models[name].model_validate_json(record.data))
    if not chunks:
        raise NoEeg(f"{path} holds no {EEG_KEY} messages (namespace {namespace!r})")
    return assemble(chunks, _events(messages), start_wall_ns or 0)
