"""Encoding and decoding of registry messages: JSON bytes on the wire, validated on the way in.

A message with a binary field may travel in the binary form (:mod:`services.binary_form`): the
field's bytes as the payload, the JSON of its other fields beside them; :func:`encode_parts`
produces it, :func:`decode` takes both forms."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

from pydantic import ValidationError

from schemas.base import Message
from schemas.registry import KeyError_, Topic, split_namespace, topic_for_key
from services.binary_form import BinaryField, BinaryFormError, binary_field, joined_object, split, standard_size


class DecodeError(ValueError):
    """A payload that is not a valid message for its key. ``reason`` says why, in one line;
    ``kind`` names the failure (``unknown_key``, ``too_large``, or pydantic's error type of the
    first problem: ``json_invalid``, ``missing``, ``finite_number``, ...), so logs can be
    rate-limited per kind without hiding a new kind of fault."""

    def __init__(self, key: str, reason: str, kind: str = "") -> None:
        super().__init__(f"{key}: {reason}")
        self.key = key
        self.reason = reason
        self.kind = kind


class EncodeError(ValueError):
    """A message that must not be sent on its key (wrong type, too large)."""


@dataclass(frozen=True)
class Decoded:
    key: str
    topic: Topic
    param: str | None
    """The placeholder value of the key (``head`` in ``cmd/joints/head``), if the topic has one."""
    message: Message


def encode(topic: Topic, key: str, message: Message) -> bytes:
    """Serialise ``message`` for ``key`` after checking it is the topic's type and fits."""
    if type(message) is not topic.model:
        raise EncodeError(f"{key}: expected {topic.model.__name__}, got {type(message).__name__}")
    # not the serializer's to_json (bytes without the str, ~7 µs less cold for a JointState): with it
    # the recorder's resting memory in tests/test_recorder_bound.py came out up to 30 MB lower and
    # its growth under the flood past the test's margin (same peak), for a reason not found yet
    payload = message.model_dump_json().encode()
    if len(payload) > topic.max_payload_bytes:
        raise EncodeError(f"{key}: payload of {len(payload)} bytes exceeds the limit of {topic.max_payload_bytes}")
    return payload


def encode_parts(topic: Topic, key: str, message: Message) -> tuple[bytes, BinaryField | None]:
    """``(JSON, binary field)`` for ``key``: the binary form if the topic's model has a binary
    field (the JSON of the rest and the field's bytes), else the standard JSON and ``None``. The
    size limit applies to the standard form either way."""
    field = binary_field(topic.model)
    if field is None:
        return encode(topic, key, message), None
    if type(message) is not topic.model:
        raise EncodeError(f"{key}: expected {topic.model.__name__}, got {type(message).__name__}")
    payload, binary = split(message, field)
    size = standard_size(len(payload), field, len(binary.data))
    if size > topic.max_payload_bytes:
        raise EncodeError(f"{key}: payload of {size} bytes exceeds the limit of {topic.max_payload_bytes}")
    return payload, binary


def _summarise(error: ValidationError) -> str:
    parts = []
    for item in error.errors(include_url=False)[:3]:
        location = ".".join(str(p) for p in item["loc"]) or "<root>"
        parts.append(f"{location}: {item['msg']}")
    more = error.error_count() - len(parts)
    return "; ".join(parts) + (f" (+{more} more)" if more > 0 else "")


@lru_cache(maxsize=4096)
def _route(key: str, namespace: str) -> tuple[Topic, str | None]:
    """The registry row of a concrete key and its placeholder value, cached: the registry scan
    costs ~10 µs per sample, more than validating a small message. Unknown keys raise and are
    not cached, so a flood of bad keys cannot grow the cache."""
    topic = topic_for_key(key, namespace)
    name = split_namespace(key, namespace)
    assert name is not None
    matched = topic.match(name)
    return topic, matched if isinstance(matched, str) else None


def decode(key: str, payload: bytes, namespace: str, binary: BinaryField | None = None) -> Decoded:
    """Decode and validate a payload received on ``key``: the standard JSON, or with ``binary``
    the JSON of a sample in the binary form and its field's bytes; raises :class:`DecodeError`."""
    try:
        topic, param = _route(key, namespace)
    except KeyError_ as exc:
        raise DecodeError(key, str(exc), "unknown_key") from None
    size = len(payload)
    if binary is not None:
        size = standard_size(size, binary.field, len(binary.data))
    if size > topic.max_payload_bytes:
        reason = f"payload of {size} bytes exceeds the limit of {topic.max_payload_bytes}"
        raise DecodeError(key, reason, "too_large")
    validator = topic.model.__pydantic_validator__
    try:
        if binary is None:
            message = validator.validate_json(payload)  # model_validate_json minus its wrapper
        else:
            message = validator.validate_python(_joined(topic, payload, binary))
    except BinaryFormError as exc:
        raise DecodeError(key, f"invalid {topic.model.__name__} in the binary form: {exc.reason}", exc.kind) from None
    except ValidationError as exc:
        kind = str(exc.errors(include_url=False)[0]["type"]) if exc.error_count() else "invalid"
        raise DecodeError(key, f"invalid {topic.model.__name__}: {_summarise(exc)}", kind) from None
    return Decoded(key=key, topic=topic, param=param, message=message)


def _joined(topic: Topic, payload: bytes, binary: BinaryField) -> dict[str, object]:
    if binary_field(topic.model) != binary.field:
        raise BinaryFormError(
            f"the payload holds {binary.field!r}, which is not the binary field of {topic.model.__name__}",
            "binary_field",
        )
    return joined_object(payload, binary)
