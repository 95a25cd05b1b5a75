"""One MCAP channel per key, each carrying its message type's JSON Schema.

Schemas use the ``jsonschema`` encoding and the model's ``schema_name`` (``foxglove.CompressedImage``
...), so Foxglove decodes the JSON messages and shows its well-known types as pictures.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass

from schemas.base import Message
from schemas.registry import Topic

SCHEMA_ENCODING = "jsonschema"
MESSAGE_ENCODING = "json"

RegisterSchema = Callable[[str, str, bytes], int]
"""``(name, encoding, data) -> schema id`` (``mcap.writer.Writer.register_schema``)."""
RegisterChannel = Callable[[str, str, int, dict[str, str]], int]
"""``(topic, message_encoding, schema_id, metadata) -> channel id``."""


def json_schema_bytes(model: type[Message]) -> bytes:
    """The model's JSON Schema (an ``object`` with internal ``$defs`` only), as UTF-8 JSON."""
    schema = model.model_json_schema()
    if schema.get("type") != "object":
        raise ValueError(f"{model.__name__}: MCAP jsonschema channels need an object schema")
    return json.dumps(schema, separators=(",", ":")).encode()


@dataclass(frozen=True)
class ChannelInfo:
    channel_id: int
    schema_name: str


class ChannelTable:
    """Registers schemas and channels in one MCAP file on first use, then remembers their ids."""

    def __init__(self, register_schema: RegisterSchema, register_channel: RegisterChannel) -> None:
        self._register_schema = register_schema
        self._register_channel = register_channel
        self._schema_ids: dict[type[Message], int] = {}
        self._channels: dict[str, ChannelInfo] = {}

    def channel(self, key: str, model: type[Message], topic: Topic | None = None) -> ChannelInfo:
        """The channel for ``key`` carrying ``model``; registered (with its schema) if new."""
        info = self._channels.get(key)
        if info is not None:
            return info
        schema_id = self._schema_ids.get(model)
        if schema_id is None:
            schema_id = self._register_schema(model.schema_name, SCHEMA_ENCODING, json_schema_bytes(model))
            self._schema_ids[model] = schema_id
        metadata = {"model": f"{model.__module__}.{model.__qualname__}"}
        if topic is not None:
            metadata |= {"topic": topic.name, "policy": topic.policy.value, "publisher": topic.publisher}
        channel_id = self._register_channel(key, MESSAGE_ENCODING, schema_id, metadata)
        info = ChannelInfo(channel_id, model.schema_name)
        self._channels[key] = info
        return info

    def __len__(self) -> int:
        return len(self._channels)
