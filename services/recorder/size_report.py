"""How fast a recording grows: a line every minute (``--size-report-s``) and one at the end.

    recorded 84.0 MB in the last 60 s (1.40 MB/s, 84.0 MB/min); 168.0 MB in total

Sizes are what is on disk (closed chunks; the open chunk counts once it is flushed, at least
every ``--flush-period-s``), in MB of 10⁶ bytes, per wall-clock second.
"""

from __future__ import annotations

import time
from collections.abc import Callable


def describe_growth(grown_bytes: int, seconds: float, total_bytes: int) -> str:
    """``recorded X MB in the last S s (R MB/s, M MB/min); T MB in total``."""
    rate = grown_bytes / seconds / 1e6 if seconds > 0 else 0.0
    return (
        f"recorded {grown_bytes / 1e6:.1f} MB in the last {seconds:.0f} s ({rate:.2f} MB/s, {60 * rate:.1f} MB/min); "
        f"{total_bytes / 1e6:.1f} MB in total"
    )


class SizeReport:
    """Says every ``period_s`` of wall time how much the file(s) grew (0: never)."""

    def __init__(self, period_s: float = 60.0, monotonic: Callable[[], float] = time.monotonic) -> None:
        if period_s < 0:
            raise ValueError(f"size report period must be >= 0 s (0: never), got {period_s}")
        self.period_s = period_s
        self._monotonic = monotonic
        self._start_s = self._last_s = monotonic()
        self._last_bytes = 0

    def due(self, total_bytes: int) -> str | None:
        """The line to log if a period has passed since the last one, else ``None``."""
        now = self._monotonic()
        if not self.period_s or now - self._last_s < self.period_s:
            return None
        line = describe_growth(total_bytes - self._last_bytes, now - self._last_s, total_bytes)
        self._last_s, self._last_bytes = now, total_bytes
        return line

    def final(self, total_bytes: int) -> str:
        """The whole recording's size and its average rate."""
        seconds = self._monotonic() - self._start_s
        rate = total_bytes / seconds / 1e6 if seconds > 0 else 0.0
        return f"{total_bytes / 1e6:.1f} MB in {seconds:.0f} s ({rate:.2f} MB/s, {60 * rate:.1f} MB/min)"
