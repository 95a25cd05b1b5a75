"""Lockstep on the master's side: the sim (or the clock source) steps past a tick only when every
registered participant whose period falls on that tick has answered it.

Protocol (``docs/architecture.md#lockstep``):

- a participant (a loop of :mod:`services.ticks` given a name) declares the liveliness token
  ``<ns>/lockstep/<name>/<period_ns>`` once its subscriptions exist;
- the master publishes the tick's data, then ``sim/clock`` with ``lockstep: true``;
- on each tick on its grid (:func:`on_grid`) the participant runs its loop body, which publishes
  whatever it answers with, then sends ``lockstep/ack``;
- the master, before it steps past a tick, waits until every participant on that tick has acked
  it, or until ``timeout_s`` of wall time has passed (logged, counted); a participant whose
  token vanishes (it stopped or crashed) is no longer waited for.

Every session of a lockstep run publishes on one priority lane, blocking (``SURROGATE_LOCKSTEP=1``,
:func:`services.bus.publisher_qos`), Zenoh keeps order within a lane, and each session delivers
in arrival order (:mod:`services.delivery`). So what a participant published before its ack
reaches every other session before the next tick: each loop sees, at tick ``s``, exactly what was
published in answer to the ticks before ``s``, whatever the machine's load.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterable

from schemas.base import Message
from schemas.lockstep import LockstepAck
from schemas.registry import lockstep_token_wildcard, parse_lockstep_token
from services.bus_api import Bus
from services.subscription import RateLimitedLog, Received

log = logging.getLogger("surrogate.lockstep")


def on_grid(stamp_ns: int, period_ns: int, tick_ns: int) -> bool:
    """Whether the master's tick at ``stamp_ns`` is the first at or after a multiple of ``period_ns``
    (ticks every ``tick_ns``): the ticks a participant of that period answers."""
    return stamp_ns // period_ns != (stamp_ns - tick_ns) // period_ns


def period_ns(period_s: float) -> int:
    """A period in whole nanoseconds, as participants register it."""
    if not period_s > 0:
        raise ValueError(f"a loop period must be positive, got {period_s} s")
    return round(period_s * 1e9)


class LockstepGate:
    """What the master waits for. ``wait(stamp_ns, stop)`` blocks until the tick is answered."""

    def __init__(self, bus: Bus, tick_ns: int, timeout_s: float = 5.0, clock: Callable[[], float] = time.monotonic):
        self.tick_ns = tick_ns
        self.timeout_s = timeout_s
        self._clock = clock
        self._cond = threading.Condition()
        self.participants: dict[str, int] = {}
        self._acked: dict[str, int] = {}
        self.timeouts: Counter[str] = Counter()
        self.waits = 0
        self.wait_s = 0.0
        self._warn = RateLimitedLog(log, logging.WARNING)
        self._namespace = bus.namespace
        self._unwatch = bus.watch_tokens(lockstep_token_wildcard(bus.namespace), self._on_token)
        self._sub = bus.subscribe("lockstep/ack", callback=self._on_ack)

    def _on_token(self, key: str, alive: bool) -> None:
        parsed = parse_lockstep_token(key, self._namespace)
        if parsed is None:
            return
        name, period = parsed
        with self._cond:
            if alive:
                self.participants[name] = period
            elif self.participants.get(name) == period:
                del self.participants[name]
            self._cond.notify_all()
        log.info("lockstep participant %s %s (period %.1f ms)", name, "joined" if alive else "left", period * 1e-6)

    def _on_ack(self, item: Received[Message]) -> None:
        msg = item.message
        assert isinstance(msg, LockstepAck)
        with self._cond:
            previous = self._acked.get(msg.participant, -1)
            self._acked[msg.participant] = max(previous, msg.header.stamp_ns)
            self._cond.notify_all()

    def due(self, stamp_ns: int) -> list[str]:
        """Participants that answer the tick at ``stamp_ns``."""
        with self._cond:
            return sorted(n for n, p in self.participants.items() if on_grid(stamp_ns, p, self.tick_ns))

    def wait_for_participants(self, names: Iterable[str], stop: threading.Event, timeout_s: float) -> list[str]:
        """Block until every named participant has declared itself; returns those still missing."""
        wanted = set(names)
        deadline = self._clock() + timeout_s
        with self._cond:
            while not stop.is_set():
                missing = wanted - set(self.participants)
                left = deadline - self._clock()
                if not missing or left <= 0:
                    return sorted(missing)
                self._cond.wait(min(left, 0.1))
            return sorted(wanted - set(self.participants))

    def wait(self, stamp_ns: int, stop: threading.Event) -> list[str]:
        """Block until every participant due at ``stamp_ns`` has acked it (or left); returns the
        participants that did not answer within ``timeout_s`` (each logged and counted)."""
        start = self._clock()
        deadline = start + self.timeout_s
        with self._cond:
            while True:
                waiting = [
                    n
                    for n, p in self.participants.items()
                    if on_grid(stamp_ns, p, self.tick_ns) and self._acked.get(n, -1) < stamp_ns
                ]
                left = deadline - self._clock()
                if not waiting or stop.is_set() or left <= 0:
                    break
                self._cond.wait(min(left, 0.1))
        self.waits += 1
        self.wait_s += self._clock() - start
        if waiting and not stop.is_set():
            for name in waiting:
                self.timeouts[name] += 1
                self._warn(
                    name,
                    f"lockstep: {name} did not answer the tick at {stamp_ns * 1e-9:.3f} s within {self.timeout_s:g} s; "
                    "stepping on (this run is no longer deterministic)",
                    self.timeouts[name],
                )
            return sorted(waiting)
        return []

    def close(self) -> None:
        self._unwatch()
        self._sub.close()
