"""Delivery of received samples to subscriptions, off Zenoh's receive thread, in arrival order.

Zenoh calls a subscriber's handler on its receive thread; if that handler decodes a 1.6 MB camera
frame, or waits for the GIL behind a busy consumer, every other subscription of the session waits
too, and the router's queue towards the session fills. So the receive thread does only this:
append ``(subscription, key, bytes, receive time)`` to one inbox and return. One delivery thread
per session takes the inbox in arrival order and hands each sample to its subscription
(:meth:`services.subscription.Subscription.feed`: a queue append, or decoding and a callback).

Arrival order across keys is what makes lockstep deterministic (``docs/architecture.md``): a
clock tick is delivered only after every sample that arrived before it, and a callback that
blocks (the barrier of :mod:`services.ticks`) holds back only what arrived after it.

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
from services.subscription import Subscription

log = logging.getLogger("surrogate.bus")
CALLBACK_BACKLOG = 8
"""Samples of one ``latest`` key a callback may have waiting before the oldest are skipped: enough
for a consumer descheduled for a few periods on a loaded machine, little for a sustained overload."""


class _Entry:
    __slots__ = ("key", "payload", "receive_ns", "sub", "superseded")

    def __init__(self, sub: Subscription, key: str, payload: bytes, receive_ns: int) -> None:  # type: ignore[type-arg]
        self.sub = sub
        self.key = key
        self.payload = payload
        self.receive_ns = receive_ns
        self.superseded = False


class Delivery:
    """The inbox and the thread that empties it (``threaded=False``: deliver in the caller's thread,
    as the in-memory bus does for unit tests). The inbox is a C ``SimpleQueue``: the receive
    thread's put and the delivery thread's wake-up are as cheap as Python allows."""

    def __init__(self, name: str = "delivery", threaded: bool = True) -> None:
        self.threaded = threaded
        self._lock = threading.Lock()
        self._inbox: queue.SimpleQueue[_Entry | None] = queue.SimpleQueue()
        self._pending: dict[int, deque[_Entry]] = {}
        self._closed = False
        self.delivered = 0
        self._thread: threading.Thread | None = None
        if threaded:
            self._thread = threading.Thread(target=self._run, name=name, daemon=True)
            self._thread.start()

    def put(self, sub: Subscription, key: str, payload: bytes) -> None:  # type: ignore[type-arg]
        """Called on the transport's receive thread: never decodes, never blocks for long."""
        receive_ns = time.time_ns()
        if not self.threaded:
            sub.feed(key, payload, receive_ns)
            return
        entry = _Entry(sub, key, payload, receive_ns)
        with self._lock:
            if self._closed:
                return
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
                    return
            pending.append(entry)
        self._inbox.put(entry)

    def _run(self) -> None:
        while True:
            entry = self._inbox.get()
            if entry is None:
                return
            with self._lock:
                if entry.superseded:
                    continue
                pending = self._pending.get(id(entry.sub))
                if pending:
                    pending.popleft()
            try:
                entry.sub.feed(entry.key, entry.payload, entry.receive_ns)
            except Exception:  # feed never raises; a bug here must not end delivery
                log.exception("delivering a sample of %s failed", entry.key)
            self.delivered += 1

    def forget(self, sub: Subscription) -> None:  # type: ignore[type-arg]
        """Drop what waits for a closed subscription."""
        with self._lock:
            for entry in self._pending.pop(id(sub), ()):
                entry.superseded = True

    def backlog(self) -> int:
        return self._inbox.qsize()

    def close(self, timeout_s: float = 2.0) -> None:
        """Deliver what is queued (up to ``timeout_s``), then stop the thread."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
        self._inbox.put(None)
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout_s)
