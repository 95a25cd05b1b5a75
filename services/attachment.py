"""Binary fields off the JSON: a message's ``bytes`` field travels as the Zenoh sample's attachment.

The standard form of every message is one JSON object with its binary fields base64-encoded
(pydantic's URL-safe alphabet, padded), what Foxglove's JSON schemas and MCAP recordings hold.
Encoding 230 KB of pixels to base64 and back costs more than the whole raw one-way trip through
the router, so a typed publisher whose model has exactly one top-level ``bytes`` field (today
``CompressedImage.data``) sends the **attachment form** instead:

- the sample's encoding is ``application/json;attachment=<field>``;
- its payload is the JSON of every other field (the object without ``<field>``);
- its attachment is the field's bytes, as they are.

A receiver tells the forms apart by the encoding alone, without the registry: any other encoding
(``zenoh/bytes``, ``application/json``, none) means the payload is the standard JSON, and an
attachment beside it is ignored. Both forms are valid on every key: replays of recordings, old
recordings and publishers in other languages send the standard form. :func:`standard_json`
turns the attachment form back into the standard form, byte for byte what ``model_dump_json``
gives when the field is the model's last one (``data`` is last in Foxglove's image layouts).
"""

from __future__ import annotations

import base64
import json
from functools import lru_cache
from typing import Any, NamedTuple

from pydantic import BaseModel
from pydantic_core import from_json

JSON_ENCODING = "application/json"
ATTACHMENT_SCHEMA = "attachment="
ATTACHMENT_ENCODING_PREFIX = f"{JSON_ENCODING};{ATTACHMENT_SCHEMA}"
"""An encoding that starts with this names the field the attachment holds (``...=data``)."""


class AttachmentError(ValueError):
    """A sample in the attachment form that cannot be put together (``kind`` says how)."""

    def __init__(self, reason: str, kind: str) -> None:
        super().__init__(reason)
        self.reason = reason
        self.kind = kind


class Attachment(NamedTuple):
    """The binary field of a sample in the attachment form: its name and bytes (``None``: the
    encoding named a field but the sample had no attachment, an error found when decoding)."""

    field: str
    data: bytes | None


def attachment_encoding(field: str) -> str:
    """The encoding of a sample whose attachment holds ``field``."""
    return ATTACHMENT_ENCODING_PREFIX + field


@lru_cache(maxsize=64)
def attached_field(encoding: str) -> str | None:
    """The field an encoding says the attachment holds; ``None`` for the standard form."""
    if not encoding.startswith(ATTACHMENT_ENCODING_PREFIX):
        return None
    return encoding[len(ATTACHMENT_ENCODING_PREFIX) :]


@lru_cache(maxsize=256)
def binary_field(model: type[BaseModel]) -> str | None:
    """The one top-level ``bytes`` field of ``model`` that travels as the attachment, if any.

    A model with two or more ``bytes`` fields (none today) keeps the standard form: Zenoh has one
    attachment per sample."""
    fields = [name for name, info in model.model_fields.items() if info.annotation is bytes]
    return fields[0] if len(fields) == 1 else None


def standard_size(json_bytes: int, field: str, data_bytes: int) -> int:
    """Length of the standard JSON of a message sent as ``json_bytes`` of JSON plus an attachment
    of ``data_bytes`` holding ``field``: size limits apply to the standard form, whichever is sent."""
    return json_bytes + len(field) + 6 + 4 * ((data_bytes + 2) // 3)  # ,"field":"" and padded base64


def split(message: BaseModel, field: str) -> tuple[bytes, bytes]:
    """``(JSON of the other fields, the field's bytes)``: the attachment form of ``message``."""
    data = getattr(message, field)
    return message.model_dump_json(exclude={field}).encode(), bytes(data)


def standard_json(payload: bytes, attachment: bytes | None, encoding: str) -> bytes:
    """The standard JSON of a sample: ``payload`` itself unless ``encoding`` says the attachment
    form, in which case the attachment is spliced back in as the object's last member, base64
    (URL-safe, padded, as pydantic writes it). Raises :class:`AttachmentError`."""
    field = attached_field(encoding)
    if field is None:
        return payload
    if attachment is None:
        raise AttachmentError(
            f"encoding {encoding!r} names an attachment but the sample has none", "attachment_missing"
        )
    body = payload.rstrip()
    if not body.endswith(b"}"):
        raise AttachmentError(
            f"payload of a sample in the attachment form is not a JSON object (ends {body[-16:]!r})", "json_invalid"
        )
    body = body[:-1].rstrip()
    separator = b"" if body.endswith(b"{") else b","
    member = json.dumps(field).encode() + b':"' + base64.urlsafe_b64encode(attachment) + b'"}'
    return body + separator + member


def joined_object(payload: bytes, attachment: Attachment) -> dict[str, Any]:
    """The JSON object of an attachment-form sample with the field's bytes put back (for
    validation in python mode, where a ``bytes`` value is taken as it is). Raises
    :class:`AttachmentError`."""
    if attachment.data is None:
        raise AttachmentError(
            f"encoding names the attachment field {attachment.field!r} but the sample has no attachment",
            "attachment_missing",
        )
    try:
        obj = from_json(payload, allow_inf_nan=False)  # the JSON parser of validate_json, as strict
    except ValueError as exc:
        raise AttachmentError(f"payload is not valid JSON: {exc}", "json_invalid") from None
    if not isinstance(obj, dict):
        raise AttachmentError(f"payload is a JSON {type(obj).__name__}, not an object", "json_invalid")
    if attachment.field in obj:
        raise AttachmentError(
            f"field {attachment.field!r} is both in the JSON and in the attachment", "attachment_duplicate"
        )
    obj[attachment.field] = attachment.data
    return obj
