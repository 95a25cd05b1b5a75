"""What vision reports: detected objects, the camera's pose in the map, the memorised objects."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, field_validator

from schemas.base import Message, Pose, Stamped, Time

DetectorName = Literal["aruco", "textured", "body_part", "slam"]
ObjectKind = Literal["object", "body_part", "marker"]

Covariance6 = Annotated[list[float], Field(min_length=36, max_length=36)]
"""6x6 covariance, row-major, of ``[x, y, z, rx, ry, rz]``: position [m²] and a small rotation
vector applied on the left [rad²], both in the frame the pose is expressed in."""


def _check_covariance(values: list[float] | None) -> list[float] | None:
    if values is None:
        return None
    for i in range(6):
        if values[7 * i] < 0:
            raise ValueError(f"covariance diagonal element {i} is {values[7 * i]}; variances must be >= 0")
        for j in range(i + 1, 6):
            a, b = values[6 * i + j], values[6 * j + i]
            if abs(a - b) > 1e-9 * max(1.0, abs(a), abs(b)):
                raise ValueError(f"covariance is not symmetric: [{i},{j}] = {a} but [{j},{i}] = {b}")
    return values


class Detection(Message):
    """One object: identity, pose in the camera optical frame (z forward, x right, y down)."""

    object_id: str
    """``can``, ``user_head``, ``user_forearm``, ``marker_7``, ..."""
    kind: ObjectKind
    detector: DetectorName
    pose: Pose
    confidence: Annotated[float, Field(ge=0, le=1)]
    bbox: list[float] = []
    """Image box ``[x, y, width, height]`` [px], where the detector has one."""
    covariance: Covariance6 | None = None
    """Of ``pose``, in the camera optical frame (see :data:`Covariance6`); ``None``: not known."""
    map_pose: Pose | None = None
    """The same pose in the SLAM map frame (``map``: the odometry frame at start, z up), from the
    camera's pose at this frame's stamp; ``None`` while the camera is not localised."""
    measured_at: Time | None = None
    """Stamp of the frame a heavy detector (the can, the forearm: they run at their own pace, on
    a worker) measured this in, when older than this message's frame: ``pose`` is then that
    measurement carried to this frame through the camera's map poses (where the object was, seen
    from where the camera is now), ``map_pose`` the measurement in the map, ``bbox`` shifted with
    it. ``None``: measured in this very frame."""

    @field_validator("covariance")
    @classmethod
    def _covariance_ok(cls, value: list[float] | None) -> list[float] | None:
        return _check_covariance(value)


class Detections(Stamped):
    """All detections in one camera frame; ``header.frame_id`` is the optical frame."""

    detections: list[Detection]


class MemorisedObject(Message):
    """An object or body part vision has localised, kept in the map after it leaves the view."""

    object_id: str
    kind: ObjectKind
    pose: Pose
    """In the map frame (``map``)."""
    covariance: Covariance6
    """Of ``pose``, in the map frame (see :data:`Covariance6`)."""

    @field_validator("covariance")
    @classmethod
    def _covariance_ok(cls, value: list[float]) -> list[float]:
        _check_covariance(value)
        return value

    last_seen: Time
    """Sim time of the frame that last saw it."""
    sightings: Annotated[int, Field(ge=1)]
    """Frames that have seen it."""
    in_view: bool
    """Seen in the newest processed frame."""


class MemorisedObjects(Stamped):
    """Every memorised object (``header.frame_id`` = ``map``), published once per processed frame."""

    objects: list[MemorisedObject]
