"""New navigation commands take effect at the end of the current walking step (seed 001, IV-A).

"To seamlessly switch between the two modes, a new user command is taken into account only when a
walking step (of period dt = 0.7 s) is completed." Step boundaries lie on sim time at
``origin_s + k · period_s``; a command requested during a step takes effect at the next boundary
(at once if requested exactly on one), the latest request of a step winning. ``stop`` is no
exception: it too waits for the boundary, so a stop selection halts the base **within one step**
(at most ``period_s`` after it is requested). The gate applies even to the planar base of the sim,
which could stop at once, so that the sim behaves like the walking robot of the paper.
"""

from __future__ import annotations

import math

from services.planner.commands import STOP, BaseCommand

STEP_PERIOD_S = 0.7
"""dt of seed 001: the period of one walking step [s]."""
_ON_BOUNDARY_S = 1e-9


class StepGate:
    """Holds the command in force and the one waiting for the next step boundary.

    Parameters: ``period_s`` (dt) [s], ``origin_s`` the sim time of a step boundary [s], ``initial``
    the command in force before any request (``stop``). Times must not go backwards.
    """

    def __init__(self, period_s: float = STEP_PERIOD_S, origin_s: float = 0.0, initial: BaseCommand = STOP) -> None:
        if not (period_s > 0 and math.isfinite(period_s)):
            raise ValueError(f"step period must be a finite time > 0 [s], got {period_s}")
        self.period_s = period_s
        self.origin_s = origin_s
        self._active = initial
        self._pending: BaseCommand | None = None
        self._pending_at_s = math.inf
        self._last_s = -math.inf

    def next_boundary_s(self, now_s: float) -> float:
        """The first step boundary at or after ``now_s`` [s]."""
        steps = math.ceil((now_s - self.origin_s) / self.period_s - _ON_BOUNDARY_S / self.period_s)
        return self.origin_s + steps * self.period_s

    def request(self, cmd: BaseCommand, now_s: float) -> float:
        """Ask for ``cmd`` from the end of the current step; returns when it takes effect [s]."""
        self._advance(now_s)
        self._pending = cmd
        self._pending_at_s = self.next_boundary_s(now_s)
        self._advance(now_s)
        return self._pending_at_s if self._pending is not None else now_s

    def current(self, now_s: float) -> BaseCommand:
        """The command in force at ``now_s``."""
        self._advance(now_s)
        return self._active

    def force(self, cmd: BaseCommand, now_s: float) -> None:
        """Put ``cmd`` in force at once, dropping any pending request (for a fault halt on a base that
        can stop mid-step; user commands go through :meth:`request`)."""
        self._advance(now_s)
        self._active, self._pending, self._pending_at_s = cmd, None, math.inf

    @property
    def pending(self) -> BaseCommand | None:
        """The command waiting for the next boundary, if any."""
        return self._pending

    def _advance(self, now_s: float) -> None:
        if not math.isfinite(now_s):
            raise ValueError(f"sim time must be finite [s], got {now_s}")
        if now_s < self._last_s:
            raise ValueError(f"sim time went backwards: {now_s} s after {self._last_s} s")
        self._last_s = now_s
        if self._pending is not None and now_s >= self._pending_at_s - _ON_BOUNDARY_S:
            self._active, self._pending, self._pending_at_s = self._pending, None, math.inf
