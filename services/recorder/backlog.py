"""The recorder's queue between the transport thread and the writer, bounded in bytes.

Drop policy, when a sample would take the queue past ``max_bytes``:

1. the oldest queued samples of ``latest``-policy keys (images, states: the registry's
   ``Topic.policy``) go first, one by one, until the new sample fits;
2. if it still does not fit (the queue holds only ``lossless`` samples: commands, intents, EEG,
   or the sample alone is larger than the bound), the *new* sample is dropped, whatever its
   policy: what is queued is older, and a recording with a gap at its end is easier to reason
   about than one with holes in the middle.

So a lossless sample is lost only once the lossless samples alone fill the bound. Every drop is
counted per key (:attr:`Backlog.dropped`); nothing is dropped silently. Samples come out in the
order they went in.
"""

from __future__ import annotations

import threading
from collections import Counter, deque
from dataclasses import dataclass

from schemas.registry import KeyError_, QueuePolicy, topic_for_key

ENTRY_OVERHEAD_BYTES = 200
"""What one queued sample costs beyond its payload and key bytes [B]: the entry, the ``bytes``
and ``str`` object headers, the deque slot (CPython 3.11, 64-bit: ~170 B, rounded up)."""
DEFAULT_MAX_QUEUE_MB = 256.0
"""Default bound [MB]: ~19 s of the demo stack's traffic (13.6 MB/s, mostly camera frames), so a
disk that stalls for several seconds (an fsync, a USB disk waking up) loses nothing, while the
recorder stays well inside the RAM of a laptop; raise it for longer stalls."""


@dataclass(frozen=True)
class Sample:
    key: str
    payload: bytes
    receive_ns: int
    """Wall-clock receive time [ns since the Unix epoch]."""
    order: int
    """Arrival number: samples leave in this order across both policies."""

    @property
    def cost_bytes(self) -> int:
        return len(self.payload) + len(self.key) + ENTRY_OVERHEAD_BYTES


class Backlog:
    """A FIFO of bus samples bounded to ``max_bytes`` with the drop policy above. Thread-safe:
    the transport thread calls :meth:`put`, the writer thread :meth:`get`."""

    def __init__(self, max_bytes: int, namespace: str) -> None:
        if max_bytes <= 0:
            raise ValueError(f"max_bytes must be > 0, got {max_bytes}")
        self.max_bytes = max_bytes
        self.namespace = namespace
        self._latest: deque[Sample] = deque()
        self._lossless: deque[Sample] = deque()
        self._policies: dict[str, QueuePolicy] = {}
        self._cond = threading.Condition()
        self._order = 0
        self.size_bytes = 0
        """Bytes queued now (payloads, keys and :data:`ENTRY_OVERHEAD_BYTES` per sample)."""
        self.peak_bytes = 0
        self.dropped: Counter[str] = Counter()
        """Key → samples dropped since start."""
        self.received = 0

    def policy_of(self, key: str) -> QueuePolicy:
        """The registry's policy of ``key``; lossless for keys it does not know (they are
        recorded as invalid samples, with the reason, and are rare)."""
        policy = self._policies.get(key)
        if policy is None:
            try:
                policy = topic_for_key(key, self.namespace).policy
            except KeyError_:
                policy = QueuePolicy.LOSSLESS
            self._policies[key] = policy
        return policy

    def put(self, key: str, payload: bytes, receive_ns: int) -> bool:
        """Queue one sample; ``False`` if it was dropped (older latest-policy samples may be
        dropped to make room: they are counted too)."""
        policy = self.policy_of(key)
        with self._cond:
            self.received += 1
            sample = Sample(key, payload, receive_ns, self._order)
            self._order += 1
            cost = sample.cost_bytes
            while self.size_bytes + cost > self.max_bytes and self._latest:
                evicted = self._latest.popleft()
                self.size_bytes -= evicted.cost_bytes
                self.dropped[evicted.key] += 1
            if self.size_bytes + cost > self.max_bytes:
                self.dropped[key] += 1
                return False
            (self._latest if policy is QueuePolicy.LATEST else self._lossless).append(sample)
            self.size_bytes += cost
            self.peak_bytes = max(self.peak_bytes, self.size_bytes)
            self._cond.notify()
            return True

    def get(self, timeout_s: float | None = None) -> Sample | None:
        """The oldest queued sample; ``None`` if none arrives within ``timeout_s``."""
        with self._cond:
            if not self._cond.wait_for(lambda: bool(self._latest or self._lossless), timeout_s):
                return None
            return self._pop()

    def get_nowait(self) -> Sample | None:
        with self._cond:
            return self._pop() if self._latest or self._lossless else None

    def _pop(self) -> Sample:
        latest, lossless = self._latest, self._lossless
        if latest and (not lossless or latest[0].order < lossless[0].order):
            sample = latest.popleft()
        else:
            sample = lossless.popleft()
        self.size_bytes -= sample.cost_bytes
        return sample

    def __len__(self) -> int:
        with self._cond:
            return len(self._latest) + len(self._lossless)

    @property
    def dropped_total(self) -> int:
        return sum(self.dropped.values())

    def drops_snapshot(self) -> dict[str, int]:
        with self._cond:
            return dict(sorted(self.dropped.items()))
