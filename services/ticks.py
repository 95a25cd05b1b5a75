"""One way to run a periodic loop on sim time: ``for tick in ticks(bus, period_s, stop): ...``.

The loop is driven by the sim's clock (``sim/clock``, every 5 ms right after the joint states; or
a clock source, or a replayed recording): a tick fires at the first clock message at or after
each multiple of ``period_s`` of sim time (:func:`services.lockstep.on_grid`), so every service
with the same period ticks at the same sim instants. What it does when the clock misbehaves:

- **pauses** (no clock message): no ticks; after ``quiet_after_s`` of wall time one line is
  logged, and one more when the clock is back;
- **jumps forward** by more than a period: one tick at the new time, ``tick.skipped`` saying how
  many grid points were passed over (a slow loop in real time skips the same way: it always gets
  the newest tick, never a backlog);
- **jumps backward** (a replay restarting with ``--loop``, a restarted sim): the grid restarts at
  the new time, logged;
- **goes away**: as a pause; ``stop`` ends the loop within ``poll_s`` of wall time either way.

**Lockstep.** When the clock says ``lockstep`` and the loop has a ``participant`` name, the loop
is a lockstep participant (:mod:`services.lockstep`): it declares its token when iteration starts
(create the subscriptions it reads first), the delivery of this session stops at each of its
ticks until the loop body has run, and then the loop acks the tick. So the body sees exactly the
samples that arrived before the tick, and the master does not step on until it has answered. The
body must therefore not wait for new samples (read queues with ``drain``/``latest``); everything
it publishes is part of its answer. Without lockstep the same loop runs in real time.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass

from schemas.lockstep import LockstepAck
from schemas.registry import lockstep_token_key
from services.bus_api import Bus
from services.lockstep import period_ns as to_period_ns

log = logging.getLogger("surrogate.ticks")


@dataclass(frozen=True)
class Tick:
    stamp_ns: int
    """Sim time of the clock message that fired the tick [ns]."""
    skipped: int = 0
    """Grid points passed over since the previous tick (0 in lockstep and in a loop that keeps up)."""
    lockstep: bool = False

    @property
    def stamp_s(self) -> float:
        return self.stamp_ns * 1e-9


class TickLoop:
    """The state behind :func:`ticks` (one per loop); iterate it once."""

    def __init__(
        self,
        bus: Bus,
        period_s: float,
        stop: threading.Event,
        participant: str | None = None,
        poll_s: float = 0.1,
        quiet_after_s: float = 5.0,
    ) -> None:
        self.period_ns = to_period_ns(period_s)
        self.participant = participant
        self._bus = bus
        self._stop = stop
        self._poll_s = poll_s
        self._quiet_after_s = quiet_after_s
        self._clock = bus.sim_clock()
        self._cond = threading.Condition()
        self._pending: Tick | None = None
        self._index: int | None = None
        self._last_stamp: int | None = None
        self._finished = -1
        self._closed = False
        self.ticks = 0
        self.skipped = 0
        self._ack = bus.publisher("lockstep/ack") if participant else None

    # -- delivery thread -----------------------------------------------------------------------
    def _on_clock(self, stamp_ns: int, lockstep: bool) -> None:
        with self._cond:
            if self._closed:
                return
            if self._last_stamp is not None and stamp_ns < self._last_stamp:
                log.info("sim time went back from %.3f s to %.3f s: restarting the loop's grid",
                         self._last_stamp * 1e-9, stamp_ns * 1e-9)  # fmt: skip
                self._index = None
            self._last_stamp = stamp_ns
            index = stamp_ns // self.period_ns
            if self._index is not None and index <= self._index:
                return
            skipped = 0 if self._index is None else index - self._index - 1
            if self._pending is not None:  # the loop has not taken the previous one: it is behind
                skipped += self._pending.skipped + 1
            self._index = index
            self._pending = Tick(stamp_ns, skipped, lockstep)
            self._cond.notify_all()
            if lockstep and self.participant:
                # the barrier: nothing that arrived after this tick is delivered until it is answered
                while not self._closed and self._finished < stamp_ns:
                    self._cond.wait(self._poll_s)

    # -- loop thread ---------------------------------------------------------------------------
    def __iter__(self) -> Iterator[Tick]:
        remove = self._clock.add_listener(self._on_clock)
        self._bus.ready()  # the loop's subscriptions exist: the service's liveliness token may go up
        undeclare = None
        if self.participant:
            key = lockstep_token_key(self.participant, self.period_ns, self._bus.namespace)
            undeclare = self._bus.declare_token(key)
        quiet_since = time.monotonic()
        said_quiet = False
        try:
            while not self._stop.is_set():
                with self._cond:
                    if self._pending is None:
                        self._cond.wait(self._poll_s)
                    tick, self._pending = self._pending, None
                if tick is None:
                    if not said_quiet and time.monotonic() - quiet_since > self._quiet_after_s:
                        said_quiet = True
                        log.info("no sim/clock for %.0f s (is the sim or a clock source running?)", self._quiet_after_s)
                    continue
                if said_quiet:
                    said_quiet = False
                    log.info("sim/clock is back at %.3f s", tick.stamp_s)
                self.ticks += 1
                self.skipped += tick.skipped
                try:
                    yield tick
                finally:
                    if tick.lockstep and self._ack is not None:
                        self._ack.publish(
                            LockstepAck(
                                header=self._ack.header(tick.stamp_ns),
                                participant=str(self.participant),
                                period_ns=self.period_ns,
                            )
                        )
                    with self._cond:
                        self._finished = tick.stamp_ns
                        self._cond.notify_all()
                quiet_since = time.monotonic()
        finally:
            with self._cond:
                self._closed = True
                self._cond.notify_all()
            remove()
            if undeclare is not None:
                undeclare()


def ticks(
    bus: Bus,
    period_s: float,
    stop: threading.Event,
    participant: str | None = None,
    poll_s: float = 0.1,
    quiet_after_s: float = 5.0,
) -> Iterator[Tick]:
    """Ticks every ``period_s`` of sim time until ``stop`` is set (see the module docstring);
    ``participant`` names the loop for lockstep (usually the service's name)."""
    return iter(TickLoop(bus, period_s, stop, participant, poll_s, quiet_after_s))
