"""Messages laid out as Foxglove's well-known schemas, so recordings show pictures and frames.

Foxglove recognises these by exact schema name and field layout. Each also carries Surrogate's
standard ``header``; ``timestamp`` and ``frame_id`` must agree with it (checked on validation),
so a Foxglove panel and a Surrogate service read the same stamp.

Image frames are OpenCV's optical convention: +x right, +y down, +z forward.
"""

from __future__ import annotations

from typing import Annotated, Literal, TypedDict

from pydantic import Field, model_validator

from schemas.base import Base64Bytes, Header, Message, Pose, Quaternion, Stamped, Time, Vector3

PositiveInt = Annotated[int, Field(gt=0)]


class StampFields(TypedDict):
    """Keyword arguments that stamp a Foxglove-layout message consistently with its header."""

    header: Header
    timestamp: Time
    frame_id: str


class FoxgloveStamped(Stamped):
    """Header plus Foxglove's ``timestamp`` / ``frame_id`` fields, kept consistent."""

    timestamp: Time
    frame_id: str

    @model_validator(mode="after")
    def _check_header_agrees(self) -> FoxgloveStamped:
        if self.timestamp.to_ns() != self.header.stamp_ns:
            raise ValueError(
                f"timestamp ({self.timestamp.to_ns()} ns) disagrees with header.stamp_ns ({self.header.stamp_ns} ns)"
            )
        if self.frame_id != self.header.frame_id:
            raise ValueError(f"frame_id {self.frame_id!r} disagrees with header.frame_id {self.header.frame_id!r}")
        return self

    @staticmethod
    def stamp_fields(header: Header) -> StampFields:
        """The three stamp fields for a constructor: ``Model(**stamp_fields(h), ...)``."""
        return {"header": header, "timestamp": Time.from_ns(header.stamp_ns), "frame_id": header.frame_id}


RawEncoding = Literal["rgb8", "bgr8", "mono8", "16UC1", "32FC1"]

BYTES_PER_PIXEL: dict[str, int] = {"rgb8": 3, "bgr8": 3, "mono8": 1, "16UC1": 2, "32FC1": 4}


class RawImage(FoxgloveStamped):
    """``foxglove.RawImage``: row-major pixels, ``step`` bytes per row.

    Depth images are ``32FC1`` metric z-depth along the optical axis [m] or ``16UC1`` [mm].
    """

    schema_name = "foxglove.RawImage"

    width: PositiveInt
    height: PositiveInt
    encoding: RawEncoding
    step: PositiveInt
    data: Base64Bytes

    @model_validator(mode="after")
    def _check_size(self) -> RawImage:
        min_step = self.width * BYTES_PER_PIXEL[self.encoding]
        if self.step < min_step:
            raise ValueError(f"step {self.step} < width*bytes_per_pixel = {min_step} for {self.encoding}")
        if len(self.data) != self.step * self.height:
            raise ValueError(f"data has {len(self.data)} bytes, expected step*height = {self.step * self.height}")
        return self


class CompressedImage(FoxgloveStamped):
    """``foxglove.CompressedImage``: a JPEG / PNG / WebP file's bytes."""

    schema_name = "foxglove.CompressedImage"

    format: Literal["jpeg", "png", "webp"]
    data: Base64Bytes


class CameraCalibration(FoxgloveStamped):
    """``foxglove.CameraCalibration``: pinhole intrinsics of an optical frame.

    ``K`` is the row-major 3x3 camera matrix ``[fx, 0, cx, 0, fy, cy, 0, 0, 1]`` [px];
    ``P`` the 3x4 projection matrix; ``R`` the 3x3 rectification (identity here).
    """

    schema_name = "foxglove.CameraCalibration"

    width: PositiveInt
    height: PositiveInt
    distortion_model: Literal["plumb_bob", "rational_polynomial", ""] = "plumb_bob"
    D: list[float] = Field(default_factory=lambda: [0.0] * 5)
    K: Annotated[list[float], Field(min_length=9, max_length=9)]
    R: Annotated[list[float], Field(min_length=9, max_length=9)] = Field(
        default_factory=lambda: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    )
    P: Annotated[list[float], Field(min_length=12, max_length=12)]


class FrameTransform(Message):
    """``foxglove.FrameTransform``: pose of ``child_frame_id`` in ``parent_frame_id``."""

    schema_name = "foxglove.FrameTransform"

    timestamp: Time
    parent_frame_id: str
    child_frame_id: str
    translation: Vector3
    rotation: Quaternion


class FrameTransforms(Stamped):
    """``foxglove.FrameTransforms``: a batch of transforms published together."""

    schema_name = "foxglove.FrameTransforms"

    transforms: list[FrameTransform]


class PoseInFrame(FoxgloveStamped):
    """``foxglove.PoseInFrame``: one pose expressed in ``frame_id``."""

    schema_name = "foxglove.PoseInFrame"

    pose: Pose


class PosesInFrame(FoxgloveStamped):
    """``foxglove.PosesInFrame``: several poses expressed in ``frame_id`` (Foxglove draws each)."""

    schema_name = "foxglove.PosesInFrame"

    poses: list[Pose]
