"""Marker poses as the wire's ``Detection`` values (``schemas/vision.py``).

Each HMD marker gives two detections: the marker itself (``marker_<id>``, kind ``marker``) and
the user's head (``user_head``, kind ``body_part``: the head centre, oriented as the marker),
both in the camera optical frame, with the marker's image box (the ui service puts the head's
stimulus over it). The wire's ``Detection`` has no covariance field yet (see ``docs/vision.md``).
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from schemas.base import Pose, Quaternion, Vector3
from schemas.vision import Detection
from services.vision.marker_pose import MarkerPose
from services.vision.user_head import head_position
from sim.textures import HMD_MARKER_ID

USER_HEAD = "user_head"


def _pose(position_m: np.ndarray, quaternion_xyzw: np.ndarray) -> Pose:
    x, y, z = (float(v) for v in position_m)
    qx, qy, qz, qw = (float(v) for v in quaternion_xyzw)
    return Pose(position=Vector3(x=x, y=y, z=z), orientation=Quaternion(x=qx, y=qy, z=qz, w=qw))


def marker_detections(markers: list[MarkerPose]) -> list[Detection]:
    """The ``Detection`` values of ``markers``: ``marker_<id>`` for each, plus ``user_head`` for
    the HMD marker (id :data:`sim.textures.HMD_MARKER_ID`)."""
    out = []
    for marker in markers:
        quaternion = marker.quaternion_xyzw()
        bbox = [float(v) for v in marker.bbox_px]
        confidence = float(np.clip(marker.confidence, 0.0, 1.0))
        poses: list[tuple[str, Literal["marker", "body_part"], np.ndarray]] = [
            (f"marker_{marker.marker_id}", "marker", marker.position_m)
        ]
        if marker.marker_id == HMD_MARKER_ID:
            poses.append((USER_HEAD, "body_part", head_position(marker)))
        for object_id, kind, position in poses:
            out.append(
                Detection(
                    object_id=object_id,
                    kind=kind,
                    detector="aruco",
                    pose=_pose(position, quaternion),
                    confidence=confidence,
                    bbox=bbox,
                )
            )
    return out
