"""Which recorded messages a replay republishes, and on which key."""

from __future__ import annotations

from dataclasses import dataclass
from fnmatch import fnmatchcase

from schemas.registry import CLOCK_TOPIC, split_namespace
from services.recorder.invalid import INVALID_CHANNEL, InvalidSample
from services.replay.source import RecordedMessage


@dataclass(frozen=True)
class Selection:
    """A filter over a recording and the namespace remap.

    ``topics`` are shell globs over the topic name after the namespace (``sim/*``,
    ``cmd/joints/*``) or over the full key; empty means every topic; ``exclude`` globs win over
    ``topics``. ``start_s``/``end_s`` are
    seconds from the first message of the recording (``end_s=None``: to the end). The recorded
    ``sim/clock`` is always kept unless ``clock=False``, so services on sim time follow the
    replay. Samples from the invalid channel are skipped unless ``include_invalid``; then their
    raw bytes go out again on the key they arrived on.
    """

    recorded_namespace: str
    target_namespace: str
    topics: tuple[str, ...] = ()
    exclude: tuple[str, ...] = ()
    start_s: float = 0.0
    end_s: float | None = None
    clock: bool = True
    include_invalid: bool = False

    def __post_init__(self) -> None:
        if self.start_s < 0 or (self.end_s is not None and self.end_s <= self.start_s):
            raise ValueError(f"time range [{self.start_s}, {self.end_s}] s is empty or negative")

    def in_range(self, offset_s: float) -> bool:
        return offset_s >= self.start_s and (self.end_s is None or offset_s < self.end_s)

    def target_key(self, message: RecordedMessage) -> str | None:
        """The key to republish ``message`` on, or ``None`` to skip it."""
        key = message.key
        payload_key = key
        if message.invalid or split_namespace(key, self.recorded_namespace) == INVALID_CHANNEL:
            if not self.include_invalid:
                return None
            payload_key = InvalidSample.model_validate_json(message.data).key
        name = split_namespace(payload_key, self.recorded_namespace)
        if name is None:
            return None  # recorded outside the namespace: nothing to remap it to
        if name == CLOCK_TOPIC:
            return f"{self.target_namespace}/{name}" if self.clock else None
        if self.topics and not _matches(self.topics, name, payload_key):
            return None
        if _matches(self.exclude, name, payload_key):
            return None
        return f"{self.target_namespace}/{name}"

    def payload(self, message: RecordedMessage) -> bytes:
        """The bytes to send: the recorded ones, or the original bytes of an invalid sample."""
        if message.invalid:
            return InvalidSample.model_validate_json(message.data).payload
        return message.data


def _matches(globs: tuple[str, ...], name: str, key: str) -> bool:
    return any(fnmatchcase(name, g) or fnmatchcase(key, g) for g in globs)
