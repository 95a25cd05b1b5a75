"""A sim clock for a recording that has none, as ``ros2 bag play --clock`` does: ticks on the
recording's own time axis, interleaved with its messages.

Sim time is the recording's log time since its first message (the axis of ``--start``/``--end``),
so a replayed run starts at sim time 0 as a simulated one does. Ticks are ``rate / hz`` seconds
of log time apart, so they go out ``1 / hz`` seconds of wall time apart at any ``rate``; each
says ``real_time_factor = rate``.
"""

from __future__ import annotations

import math
from collections.abc import Iterator


class ClockTicks:
    """Tick times [ns of log time] due before each message of one pass over a recording."""

    def __init__(self, hz: float, rate: float, origin_log_ns: int) -> None:
        if hz <= 0 or not math.isfinite(hz):
            raise ValueError(f"clock rate must be a positive number of Hz, got {hz}")
        if rate <= 0:
            raise ValueError(
                f"a synthesised clock needs --rate > 0 (got {rate}): at 'as fast as possible' there is no "
                "real-time factor to publish"
            )
        self.hz = hz
        self.rate = rate
        self.origin_log_ns = origin_log_ns
        """Log time [ns] of the recording's first message: sim time 0."""
        self.spacing_ns = max(1, round(1e9 * rate / hz))
        self._next_ns: int | None = None

    def due(self, log_time_ns: int) -> Iterator[int]:
        """Tick log times not yet yielded up to and including ``log_time_ns``, in order. The first
        tick coincides with the first message asked about (after ``--start``, at its offset)."""
        if self._next_ns is None:
            self._next_ns = log_time_ns
        while self._next_ns <= log_time_ns:
            yield self._next_ns
            self._next_ns += self.spacing_ns

    def stamp_ns(self, tick_log_ns: int) -> int:
        """The sim time [ns] a tick says: its log time since the recording's first message."""
        return tick_log_ns - self.origin_log_ns
