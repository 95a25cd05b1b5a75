"""Keep sim time at ``rtf`` times wall time (``rtf = 0``: as fast as possible)."""

from __future__ import annotations

import time
from collections.abc import Callable


class Pacer:
    """Sleeps so that sim time advances ``rtf`` times as fast as the wall clock.

    If the simulation falls behind it does not try to catch up in a burst: the wall reference is
    moved so that lag never accumulates beyond ``max_lag_s``. ``not_before`` (a wall time on
    ``clock``) holds one wake-up back without moving the schedule: the sim passes the time its
    state went out plus an answer window, so a state that left late still gets that long for the
    commands answering it, and the periods after it keep their deadlines. The hold is honoured
    only up to ``max_hold_s`` past the deadline: a loop that is behind its schedule (an overloaded
    machine) catches up instead of waiting.
    """

    def __init__(
        self,
        rtf: float,
        max_lag_s: float = 0.25,
        max_hold_s: float = float("inf"),
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        if rtf < 0:
            raise ValueError(f"real-time factor must be >= 0, got {rtf}")
        self.rtf = rtf
        self.max_lag_s = max_lag_s
        self.max_hold_s = max_hold_s
        self._clock = clock
        self._sleep = sleep
        self._wall0: float | None = None
        self._sim0 = 0.0

    def wait(self, sim_time_s: float, not_before: float | None = None) -> float | None:
        """Block until the wall clock has caught up with ``sim_time_s`` and reached
        ``not_before``; returns the wall time (on ``clock``) it slept until, or None when it did
        not sleep."""
        if self.rtf == 0:
            return None
        now = self._clock()
        if self._wall0 is None:
            self._wall0, self._sim0 = now, sim_time_s
            return None
        due = self._wall0 + (sim_time_s - self._sim0) / self.rtf
        if now - due > self.max_lag_s:
            self._wall0 += now - due - self.max_lag_s
        if not_before is not None and due < not_before <= due + self.max_hold_s:
            due = not_before
        if due > now:
            self._sleep(due - now)
            return due
        return None
