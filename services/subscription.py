"""A typed subscription: bounded queue of samples, decoded and validated where they are consumed.

The queue policy comes from the registry (:class:`schemas.registry.QueuePolicy`):

- ``latest``: a ring of ``depth`` samples (default 1); older ones are replaced, so a slow
  consumer always reads fresh state instead of falling seconds behind;
- ``lossless``: a FIFO of ``depth`` samples (default 10,000); if it overflows the newest sample is
  dropped, counted and logged as an error (a consumer that slow is a bug to fix, not to hide).

Samples arrive as bytes (:meth:`Subscription.feed`, called in arrival order by the bus's delivery:
on Zenoh's receive thread only when that is short, see :mod:`services.delivery`; a sample in the
binary form, :mod:`services.binary_form`, brings its binary field's bytes beside) and are decoded
only when consumed: by :meth:`recv`, :meth:`drain` and :meth:`latest` on the consumer's thread, or
just before a callback runs. A
``latest`` sample that is replaced unread is never decoded, so a 1.6 MB camera frame nobody looks
at costs nothing but its copy. Samples that fail validation are counted per key and logged with
the key and reason when they are decoded; they never reach the consumer and never stop the
subscription (a ``latest`` sample replaced before anyone read it is counted as dropped, not
checked).
"""

from __future__ import annotations

import logging
import threading
import time
from collections import Counter, deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Generic, TypeVar

from schemas.base import Message
from schemas.registry import QueuePolicy
from services.binary_form import BinaryField
from services.codec import DecodeError, decode

log = logging.getLogger("surrogate.bus")

M = TypeVar("M", bound=Message)

DEFAULT_DEPTH = {QueuePolicy.LATEST: 1, QueuePolicy.LOSSLESS: 10_000}
LOG_EVERY_S = 5.0


@dataclass(frozen=True)
class Received(Generic[M]):
    key: str
    param: str | None
    message: M
    receive_ns: int
    """Wall-clock receive time (``time.time_ns()``)."""


@dataclass(frozen=True)
class RawSample:
    """A sample as it came off the wire, not yet decoded."""

    key: str
    payload: bytes
    receive_ns: int
    binary: BinaryField | None = None


class RateLimitedLog:
    """Logs the first occurrence per key (and kind of fault) at once, then at most once every
    ``LOG_EVERY_S``: a flood cannot fill the log, and a new kind of fault is never hidden."""

    def __init__(self, logger: logging.Logger, level: int) -> None:
        self._logger = logger
        self._level = level
        self._last: dict[str, float] = {}

    def __call__(self, key: str, text: str, count: int, kind: str = "") -> None:
        now = time.monotonic()
        slot = f"{key}#{kind}"
        if now - self._last.get(slot, -1e9) >= LOG_EVERY_S:
            self._last[slot] = now
            self._logger.log(self._level, "%s (%d so far on this key)", text, count)


class Subscription(Generic[M]):
    """Samples of one key expression. Thread-safe: fed by the bus's delivery, read by the consumer."""

    def __init__(
        self,
        key_expr: str,
        namespace: str,
        policy: QueuePolicy,
        depth: int | None = None,
        callback: Callable[[Received[M]], None] | None = None,
    ) -> None:
        self.key_expr = key_expr
        self.namespace = namespace
        self.policy = policy
        self.depth = depth or DEFAULT_DEPTH[policy]
        self.callback = callback
        self.callback_may_block = False
        """Set by an owner whose callback may wait (the clock's, whose listeners hold the lockstep
        barrier): it then always runs on the delivery thread, never on Zenoh's receive thread
        (:mod:`services.delivery`)."""
        self._queue: deque[RawSample] = deque(maxlen=self.depth if policy is QueuePolicy.LATEST else None)
        self._cond = threading.Condition()
        self._last: RawSample | None = None
        self._last_decoded: tuple[RawSample, Received[M] | None] | None = None
        self.received = 0
        self.rejected: Counter[str] = Counter()
        self.dropped: Counter[str] = Counter()
        self._log_rejected = RateLimitedLog(log, logging.WARNING)
        self._log_dropped = RateLimitedLog(log, logging.ERROR)
        self._closer: Callable[[], None] | None = None

    # -- delivery side ----------------------------------------------------------------------
    def feed(self, key: str, payload: bytes, receive_ns: int | None = None, binary: BinaryField | None = None) -> None:
        """One sample, in arrival order; never raises. A callback runs here (decoded first)."""
        raw = RawSample(key, payload, time.time_ns() if receive_ns is None else receive_ns, binary)
        if self.callback is not None:
            with self._cond:
                self.received += 1
                self._last = raw
            item = self._decode(raw)
            if item is None:
                return
            try:
                self.callback(item)
            except Exception:  # a consumer bug must not stop the delivery
                log.exception("callback for %s failed on a message from %s", self.key_expr, key)
            return
        with self._cond:
            self.received += 1
            self._last = raw
            if self.policy is QueuePolicy.LOSSLESS and len(self._queue) >= self.depth:
                self.dropped[key] += 1
                count = self.dropped[key]
            else:
                if self.policy is QueuePolicy.LATEST and len(self._queue) == self.depth:
                    self.dropped[key] += 1  # replaced by a newer sample: expected, not logged
                self._queue.append(raw)
                self._cond.notify_all()
                return
        self._log_dropped(
            key, f"lossless queue of {self.key_expr} full ({self.depth}); dropped a message from {key}", count
        )

    def count_dropped(self, key: str) -> None:
        """A sample of this subscription that the delivery dropped before it reached :meth:`feed`."""
        with self._cond:
            self.dropped[key] += 1
            count = self.dropped[key]
        if self.policy is QueuePolicy.LOSSLESS:
            self._log_dropped(
                key, f"delivery backlog of {self.key_expr} full ({self.depth}); dropped from {key}", count
            )

    def _decode(self, raw: RawSample) -> Received[M] | None:
        cached = self._last_decoded
        if cached is not None and cached[0] is raw:  # read by latest() already: counted once
            return cached[1]
        try:
            decoded = decode(raw.key, raw.payload, self.namespace, raw.binary)
        except DecodeError as exc:
            with self._cond:
                self.rejected[raw.key] += 1
                count = self.rejected[raw.key]
            self._log_rejected(raw.key, f"rejected message on {exc.key}: {exc.reason}", count, exc.kind)
            return None
        return Received(raw.key, decoded.param, decoded.message, raw.receive_ns)  # type: ignore[arg-type]

    # -- consumer side --------------------------------------------------------------------
    def recv(self, timeout: float | None = None) -> Received[M] | None:
        """Oldest valid queued sample, waiting up to ``timeout`` seconds (``None``: forever)."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            with self._cond:
                if not self._queue:
                    left = None if deadline is None else max(0.0, deadline - time.monotonic())
                    self._cond.wait_for(lambda: bool(self._queue), left)
                if not self._queue:
                    return None
                raw = self._queue.popleft()
            item = self._decode(raw)
            if item is not None:
                return item
            if deadline is not None and time.monotonic() >= deadline:
                return None

    def drain(self) -> list[Received[M]]:
        """Every valid queued sample, oldest first, without waiting."""
        with self._cond:
            raws = list(self._queue)
            self._queue.clear()
        return [item for item in map(self._decode, raws) if item is not None]

    def latest(self) -> Received[M] | None:
        """The newest sample ever received (queued or not), without consuming the queue; ``None``
        before the first one or if the newest one is not valid."""
        with self._cond:
            raw, cached = self._last, self._last_decoded
        if raw is None:
            return None
        if cached is not None and cached[0] is raw:
            return cached[1]
        item = self._decode(raw)
        with self._cond:
            self._last_decoded = (raw, item)
        return item

    def __iter__(self) -> Iterator[Received[M]]:
        while True:
            item = self.recv()
            if item is not None:
                yield item

    def set_closer(self, closer: Callable[[], None]) -> None:
        self._closer = closer

    def close(self) -> None:
        if self._closer is not None:
            self._closer()
            self._closer = None
