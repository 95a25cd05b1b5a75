"""Poses read from the simulation: robot frames from the encoders, ground truth, odometry.

Quaternions come out as ``[x, y, z, w]`` (the wire's order); MuJoCo's ``[w, x, y, z]`` stays
inside this module. Positions in [m].
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from services.sim.camera import optical_pose
from sim.robot import CAMERA_NAME, PALM_SITES

BASE_FRAME = "base"
ODOM_FRAME = "odom"
WORLD_FRAME = "world"
MAP_FRAME = "map"
"""Vision's map frame: ``odom`` at the first camera frame, by definition (docs/vision.md), so
``sim/tf`` joins it to ``odom`` with the identity."""
OPTICAL_FRAME = "head_camera_optical"

ROBOT_FRAMES: dict[str, tuple[str, str]] = {
    OPTICAL_FRAME: ("camera", CAMERA_NAME),
    "l_palm": ("site", PALM_SITES["left"]),
    "r_palm": ("site", PALM_SITES["right"]),
}
"""Frames that are not links, published on ``sim/tf`` relative to ``base`` (x forward, y left, z
up); ``*_palm`` lies in front of the palm where a held can's centre is. The links (``chest``,
``head``, ``l_hand`` / ``r_hand``, the URDF hand frames the wrist wrenches are expressed in, and
every other one) are published in their parent link (:mod:`services.sim.link_frames`), under
``base → root_link``."""

TRUTH_SOURCES: dict[str, tuple[str, str]] = {
    "base": ("site", "base_frame"),
    "hand_left": ("site", PALM_SITES["left"]),
    "hand_right": ("site", PALM_SITES["right"]),
    "camera": ("camera", CAMERA_NAME),
    "can": ("site", "can"),
    "user_head": ("site", "user_head"),
    "mouth": ("site", "user_mouth"),
    "forearm": ("site", "user_forearm"),
    "marker": ("site", "hmd_marker"),
}
"""Ground-truth entity (``truth/{entity}``) → where its pose is read. The camera is its OpenCV
optical frame; the marker frame is ArUco's (x right, y up, z out of the marker)."""


@dataclass(frozen=True)
class PoseXyzw:
    """Position (3,) [m] and unit quaternion (4,) ``[x, y, z, w]``."""

    position: np.ndarray
    quaternion: np.ndarray


def _quat_xyzw(rot: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(rot, dtype=float).reshape(-1))
    return np.array([q[1], q[2], q[3], q[0]])


def world_pose(model: mujoco.MjModel, data: mujoco.MjData, kind: str, name: str) -> tuple[np.ndarray, np.ndarray]:
    """World position (3,) and rotation (3, 3) of a body, site or camera (optical frame)."""
    if kind == "body":
        i = model.body(name).id
        return data.xpos[i].copy(), data.xmat[i].reshape(3, 3).copy()
    if kind == "site":
        i = model.site(name).id
        return data.site_xpos[i].copy(), data.site_xmat[i].reshape(3, 3).copy()
    if kind == "camera":
        return optical_pose(model, data, name)
    raise ValueError(f"unknown frame kind {kind!r}; use 'body', 'site' or 'camera'")


def relative(parent: tuple[np.ndarray, np.ndarray], child: tuple[np.ndarray, np.ndarray]) -> PoseXyzw:
    """Pose of ``child`` in ``parent`` (each a world (position, rotation))."""
    (p0, r0), (p1, r1) = parent, child
    return PoseXyzw(r0.T @ (p1 - p0), _quat_xyzw(r0.T @ r1))


def robot_frames(model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, PoseXyzw]:
    """Every frame of :data:`ROBOT_FRAMES` in ``base``: a function of the joint angles only (the
    same as forward kinematics from the encoders)."""
    base = world_pose(model, data, "site", "base_frame")
    return {frame: relative(base, world_pose(model, data, kind, name)) for frame, (kind, name) in ROBOT_FRAMES.items()}


def truth_poses(model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, PoseXyzw]:
    """Ground truth in the world frame, for evaluation only."""
    identity = (np.zeros(3), np.eye(3))
    return {
        entity: relative(identity, world_pose(model, data, kind, name))
        for entity, (kind, name) in TRUTH_SOURCES.items()
    }


def planar_odometry(start_yaw: float, dx: float, dy: float, dyaw: float) -> PoseXyzw:
    """Base pose in ``odom`` (the start pose) from the planar encoders: world displacement
    ``dx, dy`` [m] and heading change ``dyaw`` [rad]."""
    c, s = np.cos(start_yaw), np.sin(start_yaw)
    x, y = c * dx + s * dy, -s * dx + c * dy
    return PoseXyzw(np.array([x, y, 0.0]), np.array([0.0, 0.0, np.sin(dyaw / 2), np.cos(dyaw / 2)]))
