"""``surrogate eeg --source lsl --stream NAME``: an amplifier's LSL stream published as ``bci/eeg``.

The stream is read by :class:`services.lsl.inlet_source.LslEegSource` (montage picked by label,
µV, 256 Hz, gaps kept). Sim time: each pull that brings samples estimates where sample 0 lies,
``t0 = sim_now - rtf * age - span``: ``sim_now`` the newest sim-clock reading advanced by the wall
time since it arrived (times the real-time factor), ``age`` the wall time since the newest sample's corrected
LSL timestamp (``local_clock() - t_newest``, at least 0), scaled to sim time by the clock's
real-time factor, and ``span = t_newest - t_first`` the stream time between sample 0 and the
newest one. Every delay on the way (the tick that pulls, the transport) only makes an estimate
later, so the smallest so far is kept: ``t0`` only moves earlier, by less than a chunk in
practice, and settles within the first seconds. A stream that carries its own offset to sim time
(``desc/surrogate/lsl_minus_sim_s``, as ``surrogate lsl-out`` writes) is mapped with it exactly
instead: ``t_sim = t_lsl(sender) - offset``. Sample ``i`` is then at ``t0 + i / 256`` of sim
time, gaps included (the index after a gap comes from the LSL timestamps). A real person lives in
real time, so the sim should run at real-time factor 1; at another factor an amplifier's sample
times drift from the sim clock by ``(1 - rtf)`` seconds per second of stream (a stream paced by
sim time, as ``surrogate lsl-out``'s, stays on it). The loop does not take part in lockstep (an
amplifier cannot wait for the simulator).
"""

from __future__ import annotations

import logging
import threading
import time

import numpy as np

from schemas.bci import EegChunk
from services.bus_api import Bus
from services.clock import SimClock
from services.eeg.source import EegSource
from services.lsl.inlet_source import LslEegSource
from services.ticks import ticks

log = logging.getLogger("surrogate.eeg")
STALL_LOG_AFTER_S = 2.0
"""Wall time without samples after which a stalled stream is logged (once per stall)."""


class LslEegService:
    """Publishes the chunks an :class:`LslEegSource` has ready; :meth:`step` on every tick."""

    def __init__(self, bus: Bus, source: LslEegSource, clock: SimClock, chunk_samples: int = 32) -> None:
        assert isinstance(source, EegSource)
        self.source = source
        self.clock = clock
        self.chunk_samples = chunk_samples
        self._pub = bus.publisher("bci/eeg")
        self._t0_ns: int | None = None  # sim time of sample 0
        self._last_data_wall = time.monotonic()
        self._stall_logged = False
        self.published = 0

    def _sim_now_ns(self, tick_ns: int) -> int:
        """Sim time now: the newest clock reading advanced by the wall time since it arrived (at the
        clock's real-time factor); the tick's own stamp may be older than the samples just pulled."""
        last_wall = self.clock.last_wall_s
        if not self.clock.started or last_wall is None:
            return tick_ns
        ahead_s = min(max(0.0, time.monotonic() - last_wall), 0.05) * self.clock.real_time_factor  # paused beyond
        return max(tick_ns, self.clock.now_ns() + round(ahead_s * 1e9))

    def step(self, now_ns: int) -> int:
        """Pull from the inlet and publish every complete chunk (and the tail before a gap)."""
        import pylsl

        pulled = self.source.pull()
        if pulled:
            if self._stall_logged:
                log.info("LSL stream %r delivers again", self.source.stream_name)
            self._last_data_wall, self._stall_logged = time.monotonic(), False
        elif not self._stall_logged and time.monotonic() - self._last_data_wall > STALL_LOG_AFTER_S:
            self._stall_logged = True
            log.warning("LSL stream %r: no samples for %.1f s (stalled?)", self.source.stream_name, STALL_LOG_AFTER_S)
        if not self.source.started:
            return 0
        described = self.source.sender_lsl_minus_sim_s
        if described is not None and self._t0_ns is None:
            sender_t0 = self.source.time_of_sample(0) - self.source.clock_correction_s
            self._t0_ns = round((sender_t0 - described) * 1e9)
            log.info(
                "LSL stream %r carries its sim-time offset: sample 0 at sim time %.6f s",
                self.source.stream_name,
                self._t0_ns * 1e-9,
            )
        elif pulled and described is None:
            newest = self.source.last_input_time
            age_s = max(0.0, pylsl.local_clock() - newest) * self.clock.real_time_factor
            span_s = newest - self.source.time_of_sample(0)
            candidate = self._sim_now_ns(now_ns) - round((age_s + span_s) * 1e9)
            if self._t0_ns is None:
                log.info("LSL stream %r: sample 0 at sim time %.3f s", self.source.stream_name, candidate * 1e-9)
            elif candidate < self._t0_ns - 5_000_000:
                log.info(
                    "LSL stream %r: sample 0 moved %.1f ms earlier",
                    self.source.stream_name,
                    (self._t0_ns - candidate) * 1e-6,
                )
            if self._t0_ns is None or candidate < self._t0_ns:
                self._t0_ns = candidate  # every delay makes it later: the smallest is the best estimate
        assert self._t0_ns is not None
        fs = self.source.sample_rate_hz
        published = 0
        while True:
            n = self.source.available()
            if n == 0 or (n < self.chunk_samples and not self.source.segment_ends()):
                break
            first = self.source.next_sample
            data = self.source.read(min(n, self.chunk_samples))
            self._pub.publish(
                EegChunk(
                    header=self._pub.header(self._t0_ns + round(first * 1e9 / fs), frame_id="eeg_cap"),
                    sample_rate_hz=fs,
                    channel_names=list(self.source.channel_names),
                    first_sample=first,
                    data=np.round(data, 3).tolist(),
                )
            )
            published += 1
        self.published += published
        return published


def run_lsl(
    bus: Bus,
    stream: str,
    montage: tuple[str, ...],
    rate_hz: float,
    chunk_samples: int,
    loop_period_s: float,
    resolve_timeout_s: float,
    stop: threading.Event,
) -> None:
    """Resolve ``stream``, then publish its EEG until ``stop``; raises ``SystemExit(2)`` with a
    logged reason when the stream is not found or lacks a montage channel."""
    from services.lsl.channels import ChannelSelectionError
    from services.lsl.inlet_source import StreamNotFound

    try:
        source = LslEegSource.open(stream, montage, rate_hz, resolve_timeout_s)
    except (StreamNotFound, ChannelSelectionError, ValueError) as exc:
        log.error("%s", exc)
        raise SystemExit(2) from exc
    log.info(
        "LSL stream %r: %g Hz -> %g Hz, channels %s",
        stream,
        source.rate_in_hz,
        rate_hz,
        list(montage),
    )
    service = LslEegService(bus, source, bus.sim_clock(), chunk_samples)
    try:
        for tick in ticks(bus, loop_period_s, stop):
            service.step(tick.stamp_ns)
    finally:
        source.close()
