"""Marker poses as the wire's ``Detection`` values (``schemas/vision.py``).

Each HMD marker gives two detections: the marker itself (``marker_<id>``, kind ``marker``) and
the user's head (``user_head``, kind ``body_part``: the head centre, oriented as the marker),
both in the camera optical frame, with the marker's image box (the ui service puts the head's
stimulus over it) and the covariance (6, 6) of each point (the head's through the offset's
lever arm, as :func:`services.vision.user_head.offset_covariance`), row-major.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from schemas.base import Pose, Quaternion, Vector3
from schemas.vision import Detection
from services.vision.marker_pose import MarkerPose
from services.vision.user_head import HEAD_IN_MARKER_M, head_position
from sim.textures import HMD_MARKER_ID

USER_HEAD = "user_head"


def _pose(position_m: np.ndarray, quaternion_xyzw: np.ndarray) -> Pose:
    x, y, z = (float(v) for v in position_m)
    qx, qy, qz, qw = (float(v) for v in quaternion_xyzw)
    return Pose(position=Vector3(x=x, y=y, z=z), orientation=Quaternion(x=qx, y=qy, z=qz, w=qw))


def _offset_covariance6(marker: MarkerPose, offset_in_marker_m: np.ndarray) -> np.ndarray:
    """Covariance (6, 6) of the pose of a point rigidly offset from the marker (same rotation):
    ``p = t + R·o`` gives ``∂p/∂φ = −[R·o]×`` for a left rotation perturbation φ."""
    arm = marker.rotation @ np.asarray(offset_in_marker_m, float)
    skew = np.array([[0.0, -arm[2], arm[1]], [arm[2], 0.0, -arm[0]], [-arm[1], arm[0], 0.0]])
    jacobian = np.eye(6)
    jacobian[:3, 3:] = -skew
    return jacobian @ marker.covariance @ jacobian.T


def marker_detections(markers: list[MarkerPose]) -> list[Detection]:
    """The ``Detection`` values of ``markers``: ``marker_<id>`` for each, plus ``user_head`` for
    the HMD marker (id :data:`sim.textures.HMD_MARKER_ID`)."""
    out = []
    for marker in markers:
        quaternion = marker.quaternion_xyzw()
        bbox = [float(v) for v in marker.bbox_px]
        confidence = float(np.clip(marker.confidence, 0.0, 1.0))
        poses: list[tuple[str, Literal["marker", "body_part"], np.ndarray, np.ndarray]] = [
            (f"marker_{marker.marker_id}", "marker", marker.position_m, marker.covariance)
        ]
        if marker.marker_id == HMD_MARKER_ID:
            head_cov = _offset_covariance6(marker, HEAD_IN_MARKER_M)
            poses.append((USER_HEAD, "body_part", head_position(marker), head_cov))
        for object_id, kind, position, covariance in poses:
            symmetric = 0.5 * (covariance + covariance.T)
            out.append(
                Detection(
                    object_id=object_id,
                    kind=kind,
                    detector="aruco",
                    pose=_pose(position, quaternion),
                    confidence=confidence,
                    bbox=bbox,
                    covariance=[float(v) for v in symmetric.reshape(-1)],
                )
            )
    return out
