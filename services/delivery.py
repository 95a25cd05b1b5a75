"""Delivery of received samples to subscriptions, in arrival order, on the receive thread when
that is safe and cheap, else on one delivery thread per session.

Zenoh calls a subscriber's handler on its receive thread; if that handler decodes a 1.6 MB camera
frame, waits for the GIL behind a busy consumer, or blocks (the lockstep barrier), every other
subscription of the session waits too, and the router's queue towards the session fills. So a
sample is handed (``(subscription, key, bytes, receive time)``) to an inbox that one delivery
thread empties in arrival order, feeding each subscription
(:meth:`services.subscription.Subscription.feed`: a queue append, or decoding and a callback).

That hop costs a thread wake-up per sample (tens of µs on a loaded machine, a sixth of a small
message's latency), so when nothing is waiting to be delivered the receive thread feeds the
subscription itself (**inline**), if the feed is known to be short:

- a queue subscription (no callback): always; ``feed`` only appends the bytes (decoding happens on
  the consumer's thread);
- a callback: if its payload is at most :data:`INLINE_CALLBACK_MAX_BYTES`, the delivery allows
  inline callbacks (not in lockstep), its owner did not mark it ``callback_may_block`` (the clock's,
  whose listeners hold the lockstep barrier), and it has proven short: it runs on the delivery
  thread for its first :data:`PROBATION_SAMPLES` samples, and goes back there for a longer
  probation each time one run takes longer than :data:`INLINE_BUDGET_NS`, inline or not. So a slow
  callback holds the receive thread at most once per probation, never as a habit.

Arrival order across keys is what makes lockstep deterministic (``docs/architecture.md``): a
clock tick is delivered only after every sample that arrived before it, and a callback that
blocks (the barrier of :mod:`services.ticks`) holds back only what arrived after it. Inline
feeding keeps it: it happens only when no earlier sample is undelivered, and every feed, inline
or threaded, runs under one lock, one at a time.

Bounds: a ``latest`` subscription keeps at most ``depth`` samples waiting in the inbox, or
:data:`CALLBACK_BACKLOG` for a callback (an older one is superseded, counted as dropped, never
decoded): a callback sees every sample unless its consumer falls that far behind, and a queue
keeps only its newest anyway. A ``lossless`` one keeps at most ``depth`` (beyond it the newest is
dropped, counted and logged, as its queue does).
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections import deque

from schemas.registry import QueuePolicy
from services.binary_form import BinaryField
from services.subscription import Subscription

log = logging.getLogger("surrogate.bus")
CALLBACK_BACKLOG = 8
"""Samples of one ``latest`` key a callback may have waiting before the oldest are skipped: enough
for a consumer descheduled for a few periods on a loaded machine, little for a sustained overload."""
INLINE_CALLBACK_MAX_BYTES = 16 * 1024
"""Largest JSON payload whose callback may run on the receive thread: decoding a camera frame's
base64 there (~200 µs for 300 KB) would delay every small message behind it. A frame in the
binary form (:mod:`services.binary_form`) has a small JSON part and decodes in ~15 µs
whatever the size of its bytes (no base64), so only its JSON counts."""
INLINE_BUDGET_NS = 1_000_000
"""A callback run longer than this (wall time, decoding included) sends its subscription back to
the delivery thread for a probation."""
PROBATION_SAMPLES = 16
"""Samples a callback runs on the delivery thread before it may run inline; each overrun doubles it
(up to :data:`MAX_PROBATION_SAMPLES`)."""
MAX_PROBATION_SAMPLES = 65_536


class _Entry:
    __slots__ = ("binary", "key", "payload", "receive_ns", "sub", "superseded")

    def __init__(
        self,
        sub: Subscription,  # type: ignore[type-arg]
        key: str,
        payload: bytes,
        receive_ns: int,
        binary: BinaryField | None,
    ) -> None:
        self.sub = sub
        self.key = key
        self.payload = payload
        self.receive_ns = receive_ns
        self.binary = binary
        self.superseded = False


class _Probation:
    """How many more samples a callback subscription runs on the delivery thread."""

    __slots__ = ("left", "length")

    def __init__(self) -> None:
        self.length = PROBATION_SAMPLES
        self.left = PROBATION_SAMPLES


class Delivery:
    """The inbox and the thread that empties it (``threaded=False``: deliver in the caller's thread,
    as the in-memory bus does for unit tests). ``inline=False`` never feeds on the receive thread;
    ``inline_callbacks=False`` feeds only queue subscriptions there; ``inline_budget_ns`` is the
    run time past which a callback goes back to the delivery thread. The inbox is a C
    ``SimpleQueue``: the receive thread's put and the delivery thread's wake-up are as cheap as
    Python allows."""

    def __init__(
        self,
        name: str = "delivery",
        threaded: bool = True,
        inline: bool = True,
        inline_callbacks: bool = True,
        inline_budget_ns: int = INLINE_BUDGET_NS,
    ) -> None:
        self.threaded = threaded
        self.inline_budget_ns = inline_budget_ns
        self.inline = inline
        self.inline_callbacks = inline_callbacks
        self._lock = threading.Lock()
        self._feed_lock = threading.Lock()
        """Held around every feed: one at a time, in the order the samples were admitted."""
        self._inbox: queue.SimpleQueue[_Entry | None] = queue.SimpleQueue()
        self._pending: dict[int, deque[_Entry]] = {}
        self._probation: dict[int, _Probation] = {}
        self._undelivered = 0
        """Samples admitted (queued or being fed inline) and not yet fed or superseded."""
        self._closed = False
        self.delivered = 0
        self.delivered_inline = 0
        self._thread: threading.Thread | None = None
        if threaded:
            self._thread = threading.Thread(target=self._run, name=name, daemon=True)
            self._thread.start()

    def put(self, sub: Subscription, key: str, payload: bytes, binary: BinaryField | None = None) -> None:  # type: ignore[type-arg]
        """Called on the transport's receive thread: never decodes a large payload, never waits
        for a callback that has not proven short."""
        receive_ns = time.time_ns()
        if not self.threaded:
            sub.feed(key, payload, receive_ns, binary)
            return
        with self._lock:
            if self._closed:
                return
            if self._undelivered == 0 and self._may_feed_inline(sub, payload):
                self._undelivered = 1
                entry = None
            else:
                entry = self._admit(sub, key, payload, receive_ns, binary)
                if entry is None:
                    return
        if entry is None:
            self._feed(sub, key, payload, receive_ns, binary, inline=True)
        else:
            self._inbox.put(entry)

    def _may_feed_inline(self, sub: Subscription, payload: bytes) -> bool:  # type: ignore[type-arg]
        if not self.inline:
            return False
        if sub.callback is None:
            return True
        if not self.inline_callbacks or sub.callback_may_block or len(payload) > INLINE_CALLBACK_MAX_BYTES:
            return False
        probation = self._probation.get(id(sub))
        return probation is not None and probation.left == 0

    def _admit(
        self,
        sub: Subscription,  # type: ignore[type-arg]
        key: str,
        payload: bytes,
        receive_ns: int,
        binary: BinaryField | None,
    ) -> _Entry | None:
        """Queue a sample for the delivery thread (under ``_lock``); ``None`` if it was dropped."""
        pending = self._pending.setdefault(id(sub), deque())
        latest = sub.policy is QueuePolicy.LATEST
        bound = max(sub.depth, CALLBACK_BACKLOG) if latest and sub.callback is not None else sub.depth
        if len(pending) >= bound:
            if latest:
                oldest = pending.popleft()
                oldest.superseded = True
                sub.count_dropped(oldest.key)
            else:
                sub.count_dropped(key)
                return None
        entry = _Entry(sub, key, payload, receive_ns, binary)
        pending.append(entry)
        self._undelivered += 1
        return entry

    def _feed(
        self,
        sub: Subscription,  # type: ignore[type-arg]
        key: str,
        payload: bytes,
        receive_ns: int,
        binary: BinaryField | None,
        inline: bool,
    ) -> None:
        with self._feed_lock:
            start = time.perf_counter_ns()
            try:
                sub.feed(key, payload, receive_ns, binary)
            except Exception:  # feed never raises; a bug here must not end delivery
                log.exception("delivering a sample of %s failed", key)
            took_ns = time.perf_counter_ns() - start
        with self._lock:
            self._undelivered -= 1
            self.delivered += 1
            if inline:
                self.delivered_inline += 1
            if sub.callback is not None:
                self._judge(sub, took_ns, inline)

    def _judge(self, sub: Subscription, took_ns: int, inline: bool) -> None:  # type: ignore[type-arg]
        """Update a callback's probation after one run of ``took_ns`` (under ``_lock``)."""
        probation = self._probation.get(id(sub))
        if probation is None:
            probation = self._probation[id(sub)] = _Probation()
        if took_ns > self.inline_budget_ns:
            if inline or probation.left == 0:
                probation.length = min(2 * probation.length, MAX_PROBATION_SAMPLES)
                log.debug(
                    "callback of %s took %.1f ms: on the delivery thread for %d samples",
                    sub.key_expr,
                    took_ns / 1e6,
                    probation.length,
                )
            probation.left = probation.length
        elif probation.left > 0:
            probation.left -= 1

    def _run(self) -> None:
        while True:
            entry = self._inbox.get()
            if entry is None:
                return
            with self._lock:
                if entry.superseded:
                    self._undelivered -= 1
                    continue
                pending = self._pending.get(id(entry.sub))
                if pending:
                    pending.popleft()
            self._feed(entry.sub, entry.key, entry.payload, entry.receive_ns, entry.binary, inline=False)

    def forget(self, sub: Subscription) -> None:  # type: ignore[type-arg]
        """Drop what waits for a closed subscription."""
        with self._lock:
            for entry in self._pending.pop(id(sub), ()):
                entry.superseded = True
            self._probation.pop(id(sub), None)

    def backlog(self) -> int:
        return self._inbox.qsize()

    @property
    def undelivered(self) -> int:
        """Samples accepted and not yet fed (0: the next one may be fed inline)."""
        with self._lock:
            return self._undelivered

    def close(self, timeout_s: float = 2.0) -> None:
        """Deliver what is queued (up to ``timeout_s``), then stop the thread."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
        self._inbox.put(None)
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout_s)
