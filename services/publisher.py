"""A typed publisher for one concrete key: checks the type, serialises once (in the binary form
when its model has a binary field, :mod:`services.binary_form`), numbers the headers."""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING, Generic, TypeVar

from schemas.base import Header, Message
from schemas.registry import Topic
from services.codec import encode_parts

if TYPE_CHECKING:
    from services.bus_api import Bus

M = TypeVar("M", bound=Message)


class Publisher(Generic[M]):
    """Typed publisher for one concrete key: checks the type, serialises once, numbers headers."""

    def __init__(self, bus: Bus, topic: Topic, key: str) -> None:
        self.topic = topic
        self.key = key
        self._bus = bus
        self._seq = 0
        self._lock = threading.Lock()
        self.published = 0

    def header(self, stamp_ns: int, frame_id: str = "") -> Header:
        """A header with this publisher's next sequence number."""
        with self._lock:
            seq = self._seq
            self._seq += 1
        return Header(stamp_ns=stamp_ns, frame_id=frame_id, seq=seq)

    def publish(self, message: M) -> None:
        """Send ``message``; in the binary form if its model has a binary field."""
        payload, binary = encode_parts(self.topic, self.key, message)
        if binary is None:
            self._bus.put_raw(self.key, payload, self.topic)
        else:
            self._bus.put_binary(self.key, payload, binary, self.topic)
        self.published += 1
