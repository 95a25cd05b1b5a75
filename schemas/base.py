"""Base message type and the small value types every message is built from.

Wire conventions (see ``docs/wire.md``):

- JSON on the wire, one message per sample;
- SI units (m, rad, s, N, N·m); frames right-handed, x forward, y left, z up;
- quaternions ``[x, y, z, w]`` (MuJoCo's ``[w, x, y, z]`` is converted at the sim boundary only);
- every message carries a :class:`Header` stamped with *sim* time in nanoseconds.
"""

from __future__ import annotations

import base64
from typing import Annotated, Any, ClassVar

from pydantic import BaseModel, ConfigDict, Field, PlainSerializer, WithJsonSchema

NonNegInt = Annotated[int, Field(ge=0)]


def standard_base64(data: bytes) -> str:
    """RFC 4648 base64 with the standard alphabet (``+/``), padded: what JSON Schema's
    ``contentEncoding: base64`` and Foxglove's JSON decoders read. pydantic's
    ``ser_json_bytes="base64"`` writes the URL-safe alphabet (``-_``) instead."""
    return base64.b64encode(data).decode("ascii")


#: Binary payloads (image data): base64 strings on the wire, declared as Foxglove expects.
#: Written in the standard alphabet; read in either (``val_json_bytes``), so recordings made
#: before the alphabet was fixed still decode.
Base64Bytes = Annotated[
    bytes,
    PlainSerializer(standard_base64, return_type=str, when_used="json"),
    WithJsonSchema({"type": "string", "contentEncoding": "base64"}),
]


class Message(BaseModel):
    """Base of every value on the wire: immutable, strict about unknown fields, finite floats.

    ``schema_name`` is the name the recorder writes into MCAP; Foxglove's well-known types use
    Foxglove's exact names (``foxglove.RawImage``) so recordings show pictures.
    """

    model_config = ConfigDict(
        frozen=True,
        extra="forbid",
        allow_inf_nan=False,
        ser_json_bytes="base64",
        val_json_bytes="base64",
    )

    schema_name: ClassVar[str] = ""

    @classmethod
    def __pydantic_init_subclass__(cls, **kwargs: Any) -> None:
        super().__pydantic_init_subclass__(**kwargs)
        if "schema_name" not in cls.__dict__:
            cls.schema_name = f"surrogate.{cls.__name__}"


class Time(Message):
    """Foxglove's time layout: whole seconds and nanoseconds."""

    sec: NonNegInt
    nsec: Annotated[int, Field(ge=0, lt=1_000_000_000)]

    @classmethod
    def from_ns(cls, stamp_ns: int) -> Time:
        return cls(sec=stamp_ns // 1_000_000_000, nsec=stamp_ns % 1_000_000_000)

    def to_ns(self) -> int:
        return self.sec * 1_000_000_000 + self.nsec


class Header(Message):
    """Sim-time stamp [ns], the frame the payload is expressed in, and a per-key sequence number."""

    stamp_ns: NonNegInt
    frame_id: str = ""
    seq: NonNegInt = 0


class Vector3(Message):
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0

    def to_list(self) -> list[float]:
        return [self.x, self.y, self.z]


class Quaternion(Message):
    """Unit quaternion, ``[x, y, z, w]`` order (scalar last)."""

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    w: float = 1.0

    def to_list(self) -> list[float]:
        """``[x, y, z, w]``."""
        return [self.x, self.y, self.z, self.w]


class Pose(Message):
    """Foxglove's Pose layout: position [m] and orientation of a frame in its parent."""

    position: Vector3 = Vector3()
    orientation: Quaternion = Quaternion()


class Stamped(Message):
    """A message whose first field is the standard header."""

    header: Header
