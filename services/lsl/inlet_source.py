"""An amplifier's Lab Streaming Layer stream as an :class:`services.eeg.source.EegSource`: the
decoder's montage picked by label, scaled to µV, resampled to 256 Hz, gaps kept as gaps.

Time. Each chunk's LSL timestamps (the sender's clock) plus ``inlet.time_correction()`` (refreshed
every ``TIME_CORRECTION_EVERY_S``) give the receiver's ``pylsl.local_clock()``. Output sample ``i``
lies at local time ``time_of_sample(i) = t_first + i / rate_out_hz``, where ``t_first`` is the
corrected timestamp of the stream's first sample; between gaps the index counts samples (the
device's clock, not its nominal rate, sets the pace).

Gaps. When a chunk's first timestamp is later than the previous sample's by more than
``gap_tolerance_s`` beyond one sample period (a stalled or restarted outlet, a lost connection), the
current segment ends and the next starts at index ``round((t - t_first) * rate_out_hz)``: a jump
in :attr:`next_sample`, which is how ``bci/eeg`` shows a gap (``EegChunk.first_sample``). The
resampler restarts at each segment, so the last ``resampler.delay_s_at_input`` (39 ms at 500 Hz)
before a gap is not produced.
"""

from __future__ import annotations

import contextlib
import logging
import time
from collections import deque
from dataclasses import dataclass

import numpy as np

from services.lsl.channels import microvolt_factors, pick_channels
from services.lsl.resample import StreamingResampler

log = logging.getLogger("surrogate.eeg.lsl")
TIME_CORRECTION_EVERY_S = 5.0
"""How often (wall clock) the inlet's clock offset is re-estimated."""


def _described_offset(info: object) -> float | None:
    text = info.desc().child("surrogate").child_value("lsl_minus_sim_s")  # type: ignore[attr-defined]
    try:
        return float(text) if text else None
    except ValueError:
        log.warning("ignoring desc/surrogate/lsl_minus_sim_s %r: not a number", text)
        return None


class StreamNotFound(RuntimeError):
    """No LSL stream of that name answered in time."""


@dataclass
class _Segment:
    first_index: int
    data: np.ndarray  # (n_channels, n) µV, resampled, not read yet
    ended: bool = False


class LslEegSource:
    """EEG from a ``pylsl.StreamInlet``, at ``rate_out_hz``, channels in ``montage`` order."""

    def __init__(
        self,
        inlet: object,
        montage: tuple[str, ...],
        rate_out_hz: float = 256.0,
        gap_tolerance_s: float = 0.05,
    ) -> None:
        info = inlet.info()  # type: ignore[attr-defined]
        self._inlet = inlet
        self.stream_name = str(info.name())
        self.rate_in_hz = float(info.nominal_srate())
        if self.rate_in_hz <= 0:
            raise ValueError(f"LSL stream {self.stream_name!r} has an irregular rate; EEG needs a nominal rate")
        self.sender_lsl_minus_sim_s = _described_offset(info)
        """``t_lsl - t_sim`` [s] in the sender's clock, when the stream says so (``surrogate lsl-out``)."""
        labels = info.get_channel_labels() or []
        self._columns = pick_channels(labels, montage, f"LSL stream {self.stream_name!r}")
        self._to_uv = microvolt_factors(info.get_channel_units(), self._columns, f"LSL stream {self.stream_name!r}")
        self.montage = montage
        self.rate_out_hz = rate_out_hz
        self.gap_tolerance_s = gap_tolerance_s
        self._resampler = StreamingResampler(self.rate_in_hz, rate_out_hz, len(montage))
        self._segments: deque[_Segment] = deque()
        self._next_sample = 0
        self._t_first: float | None = None  # corrected LSL time of the first sample
        self._t_segment: float | None = None  # corrected LSL time of the current segment's first input
        self._segment_index = 0  # output index of the current segment's first sample
        self._last_t: float | None = None
        self._offset_s = 0.0
        self._offset_wall: float | None = None
        self.gaps = 0
        self.last_gap_s = 0.0
        self._refresh_time_correction(timeout=5.0)

    @classmethod
    def open(
        cls, stream_name: str, montage: tuple[str, ...], rate_out_hz: float = 256.0, timeout_s: float = 10.0
    ) -> LslEegSource:
        """Resolve the stream named ``stream_name`` and open an inlet on it."""
        import pylsl

        found = pylsl.resolve_byprop("name", stream_name, minimum=1, timeout=timeout_s)
        if not found:
            raise StreamNotFound(f"no LSL stream named {stream_name!r} answered within {timeout_s:g} s")
        inlet = pylsl.StreamInlet(found[0], max_buflen=60, recover=True)
        inlet.open_stream(timeout=timeout_s)
        return cls(inlet, montage, rate_out_hz)

    # --- EegSource ----------------------------------------------------------------------------
    @property
    def channel_names(self) -> tuple[str, ...]:
        return self.montage

    @property
    def sample_rate_hz(self) -> float:
        return self.rate_out_hz

    @property
    def next_sample(self) -> int:
        """Index of the next sample :meth:`read` returns; jumps forward over a gap."""
        if self._segments:
            return self._segments[0].first_index
        return self._next_sample

    def read(self, n_samples: int) -> np.ndarray:
        """The next ``n_samples`` of the current segment (at most :meth:`available`), (n_channels, n) [µV]."""
        if n_samples > self.available():
            raise ValueError(f"asked for {n_samples} samples, {self.available()} available before the next gap")
        segment = self._segments[0]
        data, segment.data = segment.data[:, :n_samples], segment.data[:, n_samples:]
        segment.first_index += n_samples
        self._next_sample = segment.first_index
        if segment.data.shape[1] == 0 and (segment.ended or len(self._segments) > 1):
            self._segments.popleft()
        return data

    # --- streaming ----------------------------------------------------------------------------
    def available(self) -> int:
        """Samples readable now, up to the next gap."""
        while self._segments and self._segments[0].data.shape[1] == 0 and self._segments[0].ended:
            self._segments.popleft()
        return int(self._segments[0].data.shape[1]) if self._segments else 0

    def segment_ends(self) -> bool:
        """True if a gap follows the samples :meth:`available` returns (read them, short chunk or not)."""
        return bool(self._segments) and (self._segments[0].ended or len(self._segments) > 1)

    def time_of_sample(self, index: int) -> float:
        """Receiver's ``pylsl.local_clock()`` time [s] of output sample ``index``."""
        if self._t_first is None:
            raise RuntimeError("no sample received yet")
        return self._t_first + index / self.rate_out_hz

    @property
    def clock_correction_s(self) -> float:
        """The current ``time_correction()``: receiver's clock minus sender's [s]."""
        return self._offset_s

    @property
    def last_input_time(self) -> float:
        """Corrected LSL time of the newest input sample received [s] (receiver's ``local_clock()``)."""
        if self._last_t is None:
            raise RuntimeError("no sample received yet")
        return self._last_t

    @property
    def started(self) -> bool:
        return self._t_first is not None

    def pull(self) -> int:
        """Take everything the inlet holds (without waiting); returns the input samples taken."""
        self._refresh_time_correction(timeout=0.05)
        taken = 0
        while True:
            samples, stamps = self._inlet.pull_chunk(timeout=0.0, max_samples=4096)  # type: ignore[attr-defined]
            if not stamps:
                return taken
            x = np.asarray(samples, dtype=float)[:, self._columns].T * self._to_uv[:, None]
            self._push(x, np.asarray(stamps, dtype=float) + self._offset_s)
            taken += len(stamps)

    def _push(self, x: np.ndarray, t: np.ndarray) -> None:
        """``x`` (n_channels, n) [µV] with corrected local times ``t`` (n,) [s]."""
        period = 1.0 / self.rate_in_hz
        if self._t_first is None:
            self._t_first = self._t_segment = float(t[0])
            self._segments.append(_Segment(0, np.zeros((len(self.montage), 0))))
        elif self._last_t is not None and t[0] - self._last_t > period + self.gap_tolerance_s:
            self._start_segment(float(t[0]), float(t[0] - self._last_t - period))
        self._last_t = float(t[-1])
        out = self._resampler.push(x)
        segment = self._segments[-1]
        segment.data = np.concatenate([segment.data, out], axis=1)

    def _start_segment(self, t_start: float, gap_s: float) -> None:
        assert self._t_first is not None
        previous = self._segments[-1]
        previous.ended = True
        produced_end = self._segment_index + self._resampler.n_out
        index = max(produced_end, round((t_start - self._t_first) * self.rate_out_hz))
        self.gaps += 1
        self.last_gap_s = gap_s
        log.warning(
            "gap in LSL stream %r: %.3f s without samples; samples resume at index %d (was %d)",
            self.stream_name,
            gap_s,
            index,
            produced_end,
        )
        self._resampler.reset()
        self._segment_index = index
        self._t_segment = t_start
        self._segments.append(_Segment(index, np.zeros((len(self.montage), 0))))

    def _refresh_time_correction(self, timeout: float) -> None:
        now = time.monotonic()
        if self._offset_wall is not None and now - self._offset_wall < TIME_CORRECTION_EVERY_S:
            return
        self._offset_wall = now
        try:
            self._offset_s = float(self._inlet.time_correction(timeout=timeout))  # type: ignore[attr-defined]
        except Exception as exc:  # pylsl.TimeoutError, or a lost stream being recovered
            log.debug("time_correction unavailable (%s); keeping offset %.6f s", exc, self._offset_s)

    def close(self) -> None:
        with contextlib.suppress(Exception):  # already lost: nothing to close
            self._inlet.close_stream()  # type: ignore[attr-defined]
