"""The binary form of a message: its ``bytes`` field as the Zenoh payload, the JSON of the rest
as the sample's attachment.

The standard form of every message is one JSON object with its binary fields base64-encoded
(standard alphabet, padded), what Foxglove's JSON schemas and MCAP recordings hold.
Encoding 230 KB of pixels to base64 and back costs more than the whole raw one-way trip through
the router, so a typed publisher whose model has exactly one top-level ``bytes`` field (today
``CompressedImage.data``) sends the **binary form** instead:

- the sample's encoding is ``application/json;binary-payload=<field>``;
- its payload is the field's bytes, as they are;
- its attachment is the JSON of every other field (the object without ``<field>``).

The bytes ride in the payload, not the attachment, by measurement: through zenoh-python 1.10 a
230 KB attachment arrives ~160 µs later than the same bytes as the payload (loopback router,
same run), while a 140-byte attachment costs nothing measurable.

A receiver tells the forms apart by the encoding alone, without the registry: any other encoding
(``zenoh/bytes``, ``application/json``, none) means the payload is the standard JSON, and an
attachment beside it is ignored. Both forms are valid on every key: replays of recordings, old
recordings and publishers in other languages send the standard form. :func:`standard_json`
turns the binary form back into the standard form, byte for byte what ``model_dump_json`` gives
when the field is the model's last one (``data`` is last in Foxglove's image layouts).
"""

from __future__ import annotations

import base64
import json
from functools import lru_cache
from typing import Any, NamedTuple

from pydantic import BaseModel
from pydantic_core import from_json

JSON_ENCODING = "application/json"
BINARY_ENCODING_PREFIX = f"{JSON_ENCODING};binary-payload="
"""An encoding that starts with this names the field the payload holds (``...=data``)."""


class BinaryFormError(ValueError):
    """A sample in the binary form that cannot be put together (``kind`` says how)."""

    def __init__(self, reason: str, kind: str) -> None:
        super().__init__(reason)
        self.reason = reason
        self.kind = kind


class BinaryField(NamedTuple):
    """The binary field of a message in the binary form: its name and bytes."""

    field: str
    data: bytes


def binary_encoding(field: str) -> str:
    """The encoding of a sample whose payload holds ``field`` (the rest in the attachment)."""
    return BINARY_ENCODING_PREFIX + field


@lru_cache(maxsize=64)
def payload_field(encoding: str) -> str | None:
    """The field an encoding says the payload holds; ``None`` for the standard form."""
    if not encoding.startswith(BINARY_ENCODING_PREFIX):
        return None
    return encoding[len(BINARY_ENCODING_PREFIX) :]


@lru_cache(maxsize=256)
def binary_field(model: type[BaseModel]) -> str | None:
    """The one top-level ``bytes`` field of ``model`` that travels as the payload, if any.

    A model with two or more ``bytes`` fields (none today) keeps the standard form."""
    fields = [name for name, info in model.model_fields.items() if info.annotation is bytes]
    return fields[0] if len(fields) == 1 else None


def standard_size(json_bytes: int, field: str, data_bytes: int) -> int:
    """Length of the standard JSON of a message sent as ``json_bytes`` of JSON plus ``data_bytes``
    of ``field``: size limits apply to the standard form, whichever is sent."""
    return json_bytes + len(field) + 6 + 4 * ((data_bytes + 2) // 3)  # ,"field":"" and padded base64


def split(message: BaseModel, field: str) -> tuple[bytes, BinaryField]:
    """``(JSON of the other fields, the field)``: the binary form of ``message``."""
    return message.model_dump_json(exclude={field}).encode(), BinaryField(field, bytes(getattr(message, field)))


def standard_json(payload: bytes, attachment: bytes | None, encoding: str) -> bytes:
    """The standard JSON of a sample as it travelled: ``payload`` itself unless ``encoding`` says
    the binary form, in which case the payload's bytes are spliced into the attachment's JSON
    object as its last member, base64 (standard alphabet, padded, as ``schemas.base.Base64Bytes`` writes it). Raises
    :class:`BinaryFormError`."""
    field = payload_field(encoding)
    if field is None:
        return payload
    if not attachment:
        raise BinaryFormError(
            f"encoding {encoding!r} says the JSON is in the attachment, but there is none", "json_missing"
        )
    body = attachment.rstrip()
    if not body.endswith(b"}"):
        raise BinaryFormError(f"attachment is not a JSON object (ends {body[-16:]!r})", "json_invalid")
    body = body[:-1].rstrip()
    separator = b"" if body.endswith(b"{") else b","
    member = json.dumps(field).encode() + b':"' + base64.b64encode(payload) + b'"}'
    return body + separator + member


def joined_object(json_part: bytes, binary: BinaryField) -> dict[str, Any]:
    """The JSON object of a binary-form sample with the field's bytes put back (for validation in
    python mode, where a ``bytes`` value is taken as it is). Raises :class:`BinaryFormError`."""
    if not json_part:
        raise BinaryFormError("a sample in the binary form without its JSON attachment", "json_missing")
    try:
        obj = from_json(json_part, allow_inf_nan=False)  # the JSON parser of validate_json, as strict
    except ValueError as exc:
        raise BinaryFormError(f"attachment is not valid JSON: {exc}", "json_invalid") from None
    if not isinstance(obj, dict):
        raise BinaryFormError(f"attachment is a JSON {type(obj).__name__}, not an object", "json_invalid")
    if binary.field in obj:
        raise BinaryFormError(f"field {binary.field!r} is both in the JSON and in the payload", "binary_duplicate")
    obj[binary.field] = binary.data
    return obj
