"""A heavy detector's measurement carried to a newer frame through the camera's map poses.

The can and forearm detectors run on a worker at their own pace (:mod:`.detector_worker`), so
their newest result is usually a few frames old. Each processed frame still reports it, as the
ui (a stimulus over each detection's box) and the planner (the can's pose) want every frame to
say what is there: the measurement's map pose, seen from the camera's pose in this frame
(``T_cam_now_object = T_map_cam_now⁻¹ · T_map_object``), its box moved and scaled as the
object's centre moved in the image, and ``measured_at`` set to the frame it was measured in.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from schemas.base import Time
from schemas.vision import Detection
from services.sim.camera import Intrinsics
from services.vision.slam import se3


@dataclass(frozen=True)
class Measurement:
    """One heavy detection: as measured (``detection``, optical frame of its frame at
    ``stamp_ns``), its ``map_from_object`` (4, 4) and ``map_covariance`` (6, 6) in ``map``."""

    detection: Detection
    map_from_object: np.ndarray
    map_covariance: np.ndarray
    stamp_ns: int


def _pixel(point: np.ndarray, intrinsics: Intrinsics) -> np.ndarray:
    return np.array(
        [intrinsics.fx * point[0] / point[2] + intrinsics.cx, intrinsics.fy * point[1] / point[2] + intrinsics.cy]
    )


def carried_box(box: list[float], was_m: np.ndarray, now_m: np.ndarray, intrinsics: Intrinsics) -> list[float]:
    """``box`` ``[x, y, w, h]`` [px] of an object whose centre was at ``was_m`` and is now at
    ``now_m`` (3,) [m] in the optical frame: moved with the centre's image, scaled by the ratio of
    depths; ``[]`` if either is not in front of the camera."""
    if not box or was_m[2] <= 1e-3 or now_m[2] <= 1e-3:
        return []
    x, y, w, h = box
    scale = float(was_m[2] / now_m[2])
    centre = _pixel(now_m, intrinsics) + (np.array([x + w / 2, y + h / 2]) - _pixel(was_m, intrinsics)) * scale
    return [float(centre[0] - w * scale / 2), float(centre[1] - h * scale / 2), float(w * scale), float(h * scale)]


def carry(
    measurement: Measurement, map_from_camera: np.ndarray, stamp_ns: int, intrinsics: Intrinsics, wire_pose
) -> Detection:
    """The measurement as a detection of the frame at ``stamp_ns`` whose camera pose in the map is
    ``map_from_camera`` (4, 4); ``wire_pose`` turns a (4, 4) into the wire's ``Pose``. The
    covariance is the map one turned into this optical frame (rotation only: both blocks are
    expressed in the frame the pose is in)."""
    camera_from_map = se3.inverse(map_from_camera)
    camera_from_object = camera_from_map @ measurement.map_from_object
    turn = np.kron(np.eye(2), camera_from_map[:3, :3])
    covariance = turn @ measurement.map_covariance @ turn.T
    covariance = 0.5 * (covariance + covariance.T)
    was = np.array(measurement.detection.pose.position.to_list())
    update: dict[str, object] = {
        "pose": wire_pose(camera_from_object),
        "covariance": [float(v) for v in covariance.reshape(-1)],
        "bbox": carried_box(measurement.detection.bbox, was, camera_from_object[:3, 3], intrinsics),
        "map_pose": wire_pose(measurement.map_from_object),
    }
    if stamp_ns != measurement.stamp_ns:
        update["measured_at"] = Time.from_ns(measurement.stamp_ns)
    return measurement.detection.model_copy(update=update)
