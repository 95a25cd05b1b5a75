"""An :class:`~services.export.eeg_events.EegRecording` as EDF+ (``edfio``): one signal per channel in
µV, the events as EDF+ annotations with onsets relative to the first sample.

EDF stores 16-bit integers per data record: each channel's physical range is its own min/max
(rounded outwards to 1 µV), so the quantisation step is range / 65535 (about 0.005 µV for a
±150 µV channel). Data records last ``RECORD_S`` (one 32-sample chunk at 256 Hz); the end is
padded with zeros to a whole record. Events before the first sample are left out (counted).
"""

from __future__ import annotations

import datetime as dt
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from services.export.eeg_events import EegRecording

RECORD_S = 0.125


@dataclass(frozen=True)
class EdfReport:
    path: Path
    n_channels: int
    n_samples: int
    duration_s: float
    annotations: int
    events_before_start: int


def physical_range(row: np.ndarray) -> tuple[float, float]:
    low, high = math.floor(float(row.min())), math.ceil(float(row.max()))
    if high <= low:
        low, high = low - 1, high + 1
    return float(low), float(high)


def write_edf(recording: EegRecording, out: Path) -> EdfReport:
    import edfio

    fs = recording.sample_rate_hz
    per_record = fs * RECORD_S
    if abs(per_record - round(per_record)) > 1e-9:
        raise ValueError(f"{fs} Hz does not give a whole number of samples per {RECORD_S} s data record")
    n = recording.data.shape[1]
    padded = math.ceil(n / per_record) * round(per_record)
    data = np.zeros((recording.data.shape[0], padded))
    data[:, :n] = recording.data
    signals = [
        edfio.EdfSignal(
            data[i],
            fs,
            label=name,
            transducer_type="AgAgCl electrode",
            physical_dimension="uV",
            physical_range=physical_range(data[i]),
        )
        for i, name in enumerate(recording.channel_names)
    ]
    annotations, before = [], 0
    for event in recording.events:
        onset = event.time_s - recording.start_s
        if onset < 0:
            before += 1
            continue
        annotations.append(edfio.EdfAnnotation(round(onset, 6), event.duration_s, event.text))
    start = dt.datetime.fromtimestamp(recording.start_wall_ns * 1e-9, tz=dt.UTC) if recording.start_wall_ns else None
    edf = edfio.Edf(
        signals,
        recording=edfio.Recording(startdate=start.date()) if start else None,
        starttime=start.time().replace(microsecond=0, tzinfo=None) if start else None,
        data_record_duration=RECORD_S,
        annotations=annotations,
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    edf.write(out)
    return EdfReport(out, len(signals), n, n / fs, len(annotations), before)
