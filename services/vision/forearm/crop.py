"""Where to look for the forearm: a box around the user, placed from the HMD marker's pose.

The registration runs on a crop, not on the whole cloud (seed 001: the template is matched "on
a crop around the person"). The user is found first by the marker on the HMD
(:mod:`services.vision.markers`); the HMD is rigid on the head and the user sits, so the resting
right forearm is a fixed offset from the marker, in the marker's frame (x = the user's left,
y = up, z = the user's forward), derived from the scene's geometry in :mod:`sim.people` exactly
as :mod:`services.vision.user_head` derives the mouth. The box around it reaches forward and up
far enough to hold the forearm raised by the raise-arm experiment (up to ~0.4 m).

Without a marker pose there is :func:`coarse_crop` (everything within a range band of the
camera), and while tracking :func:`tracking_crop` (the template's extent around the last pose).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.vision.forearm.point_cloud import OrientedBox, make_transform
from sim.people import HEAD_CENTRE, HEAD_RADIUS, HMD_HALF, SHOULDER, arm_points

_MARKER_SEAT = HEAD_CENTRE + np.array([HEAD_RADIUS + HMD_HALF[0] - 0.03 + HMD_HALF[0] + 0.0005, 0.0, 0.02])
"""The HMD marker's centre in the seat frame [m] (as :mod:`services.vision.user_head` derives it)."""
_SEAT_TO_MARKER = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
"""Rows: the marker's x, y, z axes in the seat frame (x = the user's left, y = up, z = forward)."""
_ELBOW, _WRIST, _ = arm_points(SHOULDER * np.array([1.0, -1.0, 1.0]))
_FOREARM_FROM_MARKER_SEAT = (_ELBOW + _WRIST) / 2 - _MARKER_SEAT
"""Resting right mid-forearm minus the HMD marker centre, in the seat frame (x forward, y left,
z up) [m]."""
RIGHT_FOREARM_IN_MARKER_M = _SEAT_TO_MARKER @ _FOREARM_FROM_MARKER_SEAT
"""The resting right mid-forearm (axis, not surface) in the HMD marker's frame (3,) [m]."""


@dataclass(frozen=True)
class UserCropConfig:
    """The box around the resting right forearm, in the seat's axes [m]: ``forward_m``,
    ``lateral_m`` (positive to the user's left) and ``vertical_m`` are (low, high) offsets."""

    forward_m: tuple[float, float] = (-0.30, 0.45)
    lateral_m: tuple[float, float] = (-0.16, 0.16)
    vertical_m: tuple[float, float] = (-0.12, 0.42)


def user_forearm_crop(T_camera_marker: np.ndarray, config: UserCropConfig | None = None) -> OrientedBox:
    """The crop, given the HMD marker's pose ``T_camera_marker`` (4, 4) in the optical frame
    (ArUco's marker frame, as :class:`~services.vision.marker_pose.MarkerPose` reports it)."""
    cfg = config or UserCropConfig()
    # box axes: the marker's (x = user's left, y = up, z = forward); limits reordered to match
    lower_seat = np.array([cfg.forward_m[0], cfg.lateral_m[0], cfg.vertical_m[0]])
    upper_seat = np.array([cfg.forward_m[1], cfg.lateral_m[1], cfg.vertical_m[1]])
    T_marker_box = make_transform(np.eye(3), RIGHT_FOREARM_IN_MARKER_M)
    return OrientedBox(
        np.asarray(T_camera_marker, float) @ T_marker_box, _SEAT_TO_MARKER @ lower_seat, _SEAT_TO_MARKER @ upper_seat
    )


def coarse_crop(near_m: float = 0.4, far_m: float = 2.0) -> OrientedBox:
    """Everything between ``near_m`` and ``far_m`` [m] of depth: the fallback without a user pose."""
    if not 0 <= near_m < far_m:
        raise ValueError(f"coarse crop needs 0 <= near_m < far_m, got {near_m}, {far_m}")
    return OrientedBox(np.eye(4), np.array([-np.inf, -np.inf, near_m]), np.array([np.inf, np.inf, far_m]))


def tracking_crop(T_camera_forearm: np.ndarray, template_points_m: np.ndarray, margin_m: float = 0.08) -> OrientedBox:
    """The template's bounding box (forearm frame) grown by ``margin_m`` [m], at the last pose
    ``T_camera_forearm`` (4, 4); ``template_points_m`` (N, 3) [m]."""
    low, high = template_points_m.min(axis=0) - margin_m, template_points_m.max(axis=0) + margin_m
    return OrientedBox(np.asarray(T_camera_forearm, float), low, high)
