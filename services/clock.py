"""Sim time as seen by a service: follows the simulator's ``sim/clock`` messages.

Every service stamps what it publishes with sim time, so the stack can run slower or faster than
real time and results do not depend on machine speed.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from schemas.base import Message
from schemas.robot import Clock
from services.bus_api import Bus
from services.subscription import Received

TickListener = Callable[[int, bool], None]
"""``(stamp_ns, lockstep)`` for every clock message, on the bus's delivery thread, in arrival order."""


class SimClock:
    """The latest sim time published on ``sim/clock`` (also fed by a replayed recording).

    One per bus (:meth:`services.bus_api.Bus.sim_clock`). Listeners (the loops of
    :mod:`services.ticks`) hear every clock message after every sample that arrived before it.
    """

    def __init__(self, bus: Bus) -> None:
        self._cond = threading.Condition()
        self._now_ns: int | None = None
        self.real_time_factor = 1.0
        self.lockstep = False
        self.last_wall_s: float | None = None
        """``time.monotonic()`` of the newest clock message."""
        self._listeners: list[TickListener] = []
        self._sub = bus.subscribe("sim/clock", callback=self._on_clock)
        self._sub.callback_may_block = True  # listeners hold the lockstep barrier: never on the receive thread

    def _on_clock(self, item: Received[Message]) -> None:
        msg = item.message
        assert isinstance(msg, Clock)
        with self._cond:
            # a replay restarting (--loop) moves time backwards: follow it
            self._now_ns = msg.header.stamp_ns
            self.real_time_factor = msg.real_time_factor
            self.lockstep = msg.lockstep
            self.last_wall_s = time.monotonic()
            self._cond.notify_all()
            listeners = list(self._listeners)
        for listener in listeners:
            listener(msg.header.stamp_ns, msg.lockstep)

    def add_listener(self, listener: TickListener) -> Callable[[], None]:
        """Hear every clock message from now on; returns the remover."""
        with self._cond:
            self._listeners.append(listener)

        def remove() -> None:
            with self._cond:
                if listener in self._listeners:
                    self._listeners.remove(listener)

        return remove

    @property
    def started(self) -> bool:
        return self._now_ns is not None

    def now_ns(self) -> int:
        """Current sim time [ns]; 0 before the first clock message."""
        return self._now_ns or 0

    def now_s(self) -> float:
        return self.now_ns() * 1e-9

    def wait_started(self, timeout: float | None = None) -> bool:
        with self._cond:
            return self._cond.wait_for(lambda: self._now_ns is not None, timeout)

    def wait_until_ns(self, stamp_ns: int, timeout: float | None = None) -> bool:
        """Block until sim time reaches ``stamp_ns``; ``False`` on (wall-clock) timeout."""
        with self._cond:
            return self._cond.wait_for(lambda: (self._now_ns or 0) >= stamp_ns, timeout)

    def close(self) -> None:
        self._sub.close()


class ManualClock:
    """A clock a test or the simulator sets by hand; same reading interface as :class:`SimClock`."""

    def __init__(self, start_ns: int = 0) -> None:
        self._cond = threading.Condition()
        self._now_ns = start_ns
        self.real_time_factor = 1.0

    started = True

    def set_ns(self, stamp_ns: int) -> None:
        with self._cond:
            self._now_ns = stamp_ns
            self._cond.notify_all()

    def advance_ns(self, delta_ns: int) -> None:
        self.set_ns(self._now_ns + delta_ns)

    def now_ns(self) -> int:
        return self._now_ns

    def now_s(self) -> float:
        return self._now_ns * 1e-9

    def wait_started(self, timeout: float | None = None) -> bool:
        return True

    def wait_until_ns(self, stamp_ns: int, timeout: float | None = None) -> bool:
        with self._cond:
            return self._cond.wait_for(lambda: self._now_ns >= stamp_ns, timeout)

    def close(self) -> None:
        pass
