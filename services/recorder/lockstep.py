"""The recorder as a lockstep participant: in a lockstep run the master does not step past a tick
on the recorder's grid until the recorder has written everything that arrived before that tick,
so its queue never holds more than one period of traffic and nothing has to be dropped.

The recorder reads the bus raw, in arrival order, so it sees each ``sim/clock`` in its place in
the stream: when the writer reaches a lockstep clock on its grid, everything before it is in the
file (or its open chunk), and the recorder acks that tick (``docs/architecture.md#lockstep``).
"""

from __future__ import annotations

import json
from collections.abc import Callable

from schemas.lockstep import LockstepAck
from schemas.registry import CLOCK_TOPIC, key_for, lockstep_token_key
from services.bus_api import Bus
from services.lockstep import period_ns as to_period_ns

PARTICIPANT = "recorder"


class RecorderLockstep:
    """Declare the recorder's lockstep token; :meth:`written` after each sample the writer wrote."""

    def __init__(self, bus: Bus, period_s: float) -> None:
        self.period_ns = to_period_ns(period_s)
        self._clock_key = key_for(CLOCK_TOPIC, bus.namespace)
        self._ack = bus.publisher("lockstep/ack")
        self._undeclare: Callable[[], None] = bus.declare_token(
            lockstep_token_key(PARTICIPANT, self.period_ns, bus.namespace)
        )
        self._index: int | None = None
        self.acks = 0

    def written(self, key: str, payload: bytes) -> None:
        """The writer has just written this sample; answer it if it is a lockstep tick on our grid."""
        if key != self._clock_key:
            return
        try:
            clock = json.loads(payload)
            stamp_ns, lockstep = int(clock["header"]["stamp_ns"]), bool(clock.get("lockstep", False))
        except (ValueError, KeyError, TypeError):
            return  # an invalid clock sample: recorded raw with its reason, nothing to answer
        index = stamp_ns // self.period_ns
        if self._index is not None and index == self._index:
            return
        self._index = index
        if lockstep:
            self._ack.publish(
                LockstepAck(header=self._ack.header(stamp_ns), participant=PARTICIPANT, period_ns=self.period_ns)
            )
            self.acks += 1

    def close(self) -> None:
        self._undeclare()
