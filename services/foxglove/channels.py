"""One Foxglove channel per bus key, typed by the registry, as the recorder types MCAP channels.

A channel's topic is the full key (``surrogate/sim/joint_states``, as in a recording, so one
layout serves both), its schema the message type's JSON Schema under the type's ``schema_name``
(``foxglove.RawImage``, ``foxglove.CompressedImage``, ``foxglove.FrameTransforms``, ... are
passed through as registered, so Foxglove draws them; the rest are ``surrogate.*``). Payloads are
forwarded as the bytes that came off the bus; message time is the header's sim-time stamp.
"""

from __future__ import annotations

import json
import logging
import re
import threading
from dataclasses import dataclass

import foxglove

from schemas.registry import KeyError_, Topic, topic_for_key
from services.codec import DecodeError, decode
from services.recorder.channels import MESSAGE_ENCODING, SCHEMA_ENCODING, json_schema_bytes

VALIDATE_MAX_BYTES = 256 << 10
"""Payloads up to this size are validated against their type before they are forwarded; larger
ones (camera frames) only have their stamp read: validating a 1.2 MB image costs milliseconds."""
DEFAULT_MAX_PAYLOAD = 1 << 20
"""The registry's default payload bound; topics allowed more carry images (depth 1)."""
STAMP_SCAN_BYTES = 512
_STAMP = re.compile(rb'"header":\{"stamp_ns":(\d+)')
log = logging.getLogger("surrogate.foxglove")


class PayloadError(ValueError):
    """A sample that cannot be forwarded: ``reason`` says why, in one line."""

    def __init__(self, key: str, reason: str) -> None:
        super().__init__(f"{key}: {reason}")
        self.key, self.reason = key, reason


def stamp_ns(key: str, payload: bytes, validate: bool, namespace: str) -> int:
    """The header's sim-time stamp [ns] of a payload, validated first if ``validate``.

    Messages serialise their ``header`` first (``{"header":{"stamp_ns":...``), so the stamp is
    read from the first bytes; a payload laid out otherwise is parsed in full.
    """
    if validate:
        try:
            message = decode(key, payload, namespace).message
        except DecodeError as exc:
            raise PayloadError(key, exc.reason) from None
        header = getattr(message, "header", None)
        if header is None:
            raise PayloadError(key, f"{type(message).__name__} has no header to take the message time from")
        return int(header.stamp_ns)
    found = _STAMP.search(payload, 0, STAMP_SCAN_BYTES)
    if found is not None:
        return int(found.group(1))
    try:
        return int(json.loads(payload)["header"]["stamp_ns"])
    except (ValueError, KeyError, TypeError):
        raise PayloadError(key, "not a JSON object with header.stamp_ns") from None


@dataclass
class KeyChannel:
    """A bus key's Foxglove channel and what the bridge did with its samples."""

    key: str
    topic: Topic
    channel: foxglove.Channel
    depth: int
    """Samples the key keeps between bus and server (1 for images: the newest frame)."""
    forwarded: int = 0
    invalid: int = 0
    rate_dropped: int = 0
    """Images dropped because they came sooner than the image rate cap allows."""
    next_due_s: float = 0.0
    """Monotonic time [s] from which the next image of this key is taken."""


class ChannelBook:
    """Creates (advertises) a channel the first time a key is seen; unknown keys get none."""

    def __init__(self, namespace: str, depth: int, context: foxglove.Context | None = None) -> None:
        self.namespace = namespace
        self._depth = depth
        self._context = context
        self._by_key: dict[str, KeyChannel] = {}
        self._by_id: dict[int, KeyChannel] = {}
        self._lock = threading.Lock()
        self.unknown: dict[str, int] = {}
        """Keys outside the registry (not advertised) → samples seen."""

    def get(self, key: str) -> KeyChannel | None:
        """The key's channel, advertised now if the key is new; ``None`` for an unknown key."""
        entry = self._by_key.get(key)
        if entry is not None:
            return entry
        with self._lock:  # the transport may call from several threads: advertise a key once
            return self._advertise(key)

    def _advertise(self, key: str) -> KeyChannel | None:
        entry = self._by_key.get(key)
        if entry is not None or key in self.unknown:
            if entry is None:
                self.unknown[key] += 1
            return entry
        try:
            topic = topic_for_key(key, self.namespace)
        except KeyError_ as exc:
            self.unknown[key] = 1
            log.warning("not advertised (no registry type): %s", exc)
            return None
        model = topic.model
        schema = foxglove.Schema(name=model.schema_name, encoding=SCHEMA_ENCODING, data=json_schema_bytes(model))
        channel = foxglove.Channel(
            key,
            message_encoding=MESSAGE_ENCODING,
            schema=schema,
            context=self._context,
            metadata={"registry_topic": topic.name, "rate_hz": f"{topic.rate_hz:g}"},
        )
        depth = 1 if topic.max_payload_bytes > DEFAULT_MAX_PAYLOAD else self._depth
        entry = KeyChannel(key, topic, channel, depth)
        self._by_key[key] = entry
        self._by_id[channel.id()] = entry
        log.info("advertised %s (%s)", key, model.schema_name)
        return entry

    def by_id(self, channel_id: int) -> KeyChannel | None:
        return self._by_id.get(channel_id)

    def known(self, key: str) -> KeyChannel | None:
        return self._by_key.get(key)

    def entries(self) -> list[KeyChannel]:
        return list(self._by_key.values())

    def close(self) -> None:
        for entry in self._by_key.values():
            entry.channel.close()
