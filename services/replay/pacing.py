"""When to send each recorded message: wall-clock deadlines from log times, scaled by a rate."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

SPIN_S = 0.002
"""The last stretch before a deadline that :meth:`Pacer.wait` spins rather than sleeps [s]."""


class Pacer:
    """Maps recorded log times to monotonic deadlines: the first message is due at
    :meth:`restart`, each later one ``(log_time - first_log_time) / rate`` seconds after.

    ``rate`` 2 plays twice as fast; ``rate`` 0 sends as fast as possible.
    """

    def __init__(self, rate: float = 1.0, monotonic: Callable[[], float] = time.monotonic) -> None:
        if rate < 0:
            raise ValueError(f"rate must be >= 0 (0: as fast as possible), got {rate}")
        self.rate = rate
        self._monotonic = monotonic
        self._origin_log_ns: int | None = None
        self._origin_s = 0.0
        self.max_lateness_s = 0.0

    def restart(self) -> None:
        """The next message becomes the new origin (start of a loop, after a pause)."""
        self._origin_log_ns = None

    def deadline_s(self, log_time_ns: int) -> float:
        """Monotonic time [s] at which the message logged at ``log_time_ns`` is due."""
        if self._origin_log_ns is None:
            self._origin_log_ns = log_time_ns
            self._origin_s = self._monotonic()
        if self.rate == 0:
            return self._origin_s
        return self._origin_s + (log_time_ns - self._origin_log_ns) * 1e-9 / self.rate

    def wait(self, log_time_ns: int, stop: threading.Event) -> bool:
        """Sleep until the message is due; ``False`` if ``stop`` was set meanwhile.

        Sleeps until :data:`SPIN_S` before the deadline and spins the rest: a sleeping thread can
        wake several milliseconds late on a loaded machine, a spinning one is already running."""
        deadline = self.deadline_s(log_time_ns)
        delay = deadline - self._monotonic()
        if delay > SPIN_S and stop.wait(delay - SPIN_S):
            return False
        while self._monotonic() < deadline and not stop.is_set():
            pass
        if self.rate > 0:  # late: the reader fell behind, or the sleep overshot
            self.max_lateness_s = max(self.max_lateness_s, self._monotonic() - deadline)
        return not stop.is_set()
