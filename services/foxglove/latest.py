"""The slots between the bus and the WebSocket server: per key, the newest few samples.

The transport thread only appends to a bounded deque and sets an event (O(1), never blocks), so
the bridge never slows the bus, whatever its forwarding thread or its clients do; when the
forwarder falls behind, each key keeps its newest ``depth`` samples and the older ones are
dropped and counted. Keys nobody watches are not stored at all (``wanted``).
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class Sample:
    key: str
    payload: bytes


class LatestSlots:
    """Per-key bounded queues of raw samples; ``depth_of(key)`` says how many a key keeps."""

    def __init__(self, depth_of: Callable[[str], int]) -> None:
        self._depth_of = depth_of
        self._slots: dict[str, deque[bytes]] = {}
        self._lock = threading.Lock()
        self._ready = threading.Event()
        self.dropped: dict[str, int] = {}
        """Key → samples replaced by newer ones before they were forwarded."""

    def put(self, key: str, payload: bytes) -> None:
        with self._lock:
            slot = self._slots.get(key)
            if slot is None:
                slot = self._slots[key] = deque(maxlen=max(1, self._depth_of(key)))
            if len(slot) == slot.maxlen:
                self.dropped[key] = self.dropped.get(key, 0) + 1
            slot.append(payload)
        self._ready.set()

    def take(self, timeout_s: float, settle_s: float = 0.0) -> list[Sample]:
        """Everything stored, oldest first per key (waits up to ``timeout_s`` for something, then
        ``settle_s`` more, so that what arrives meanwhile is taken in the same batch)."""
        if not self._ready.wait(timeout_s):
            return []
        if settle_s > 0:
            time.sleep(settle_s)
        with self._lock:
            self._ready.clear()
            out = [Sample(key, payload) for key, slot in self._slots.items() for payload in slot]
            for slot in self._slots.values():
                slot.clear()
        return out

    def forget(self, key: str) -> None:
        """Drop what is stored for ``key`` (its last watcher left)."""
        with self._lock:
            slot = self._slots.get(key)
            if slot is not None:
                slot.clear()
