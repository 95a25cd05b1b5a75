"""A sim-time schedule: what the simulator publishes every so often (joint states, ``sim/state``,
``sim/tf``) fires on it."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Schedule:
    """Fires every ``period_s`` of sim time."""

    period_s: float
    next_s: float = 0.0

    def due(self, now_s: float) -> bool:
        if now_s + 1e-9 < self.next_s:
            return False
        self.next_s += self.period_s
        if self.next_s <= now_s:  # never queue up missed slots
            self.next_s = now_s + self.period_s
        return True
