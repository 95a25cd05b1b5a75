"""Rendered head-camera frames along a planar path of turns and steps, with the true camera
poses and a corrupted base odometry, for the SLAM tests (kinematics only, no physics)."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import mujoco
import numpy as np

from services.camera.noise import apply_camera_noise
from services.camera.noise_config import CameraNoiseConfig
from services.sim.camera import optical_pose
from services.vision.marker_views import MarkerScene
from services.vision.slam import se3


@dataclass(frozen=True)
class PathFrame:
    stamp_ns: int
    depth: np.ndarray
    """(H, W) float32 [m], 0: no reading."""
    world_from_camera: np.ndarray
    """Truth (4, 4)."""
    odom_from_camera: np.ndarray
    """From the corrupted odometry and the (exact) encoders (4, 4)."""


def planar(x: float, y: float, yaw: float) -> np.ndarray:
    """The pose (4, 4) of a base at ``(x, y)`` [m] heading ``yaw`` [rad] (world, z up)."""
    c, s = np.cos(yaw), np.sin(yaw)
    return se3.from_rotation_translation(np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]]), np.array([x, y, 0.0]))


def walk(segments: list[tuple[float, float]], step_m: float, turn_rad: float) -> list[tuple[float, float, float]]:
    """Base poses ``(x, y, yaw)`` along ``segments`` of ``(forward [m], then turn [rad])``, one
    pose per ``step_m`` of walking or ``turn_rad`` of turning."""
    x = y = yaw = 0.0
    poses = [(x, y, yaw)]
    for forward, turn in segments:
        for _ in range(round(abs(forward) / step_m)):
            x += step_m * np.sign(forward) * np.cos(yaw)
            y += step_m * np.sign(forward) * np.sin(yaw)
            poses.append((x, y, yaw))
        for _ in range(round(abs(turn) / turn_rad)):
            yaw += turn_rad * np.sign(turn)
            poses.append((x, y, yaw))
    return poses


def path_frames(
    scene: MarkerScene,
    poses: list[tuple[float, float, float]],
    odometry_scale: float = 1.0,
    odometry_yaw_bias_rad_per_m: float = 0.0,
    noise: CameraNoiseConfig | None = None,
    frame_period_ns: int = 66_666_667,
) -> Iterator[PathFrame]:
    """Each pose rendered; the odometry integrates the true increments scaled by
    ``odometry_scale`` and with a heading error of ``odometry_yaw_bias_rad_per_m`` per metre."""
    m, d = scene.model, scene.data
    odom = np.zeros(3)
    previous = poses[0]
    base_site = m.site("base_frame").id
    for i, (x, y, yaw) in enumerate(poses):
        px, py, pyaw = previous
        c, s = np.cos(-pyaw), np.sin(-pyaw)
        forward, lateral = c * (x - px) - s * (y - py), s * (x - px) + c * (y - py)
        distance = float(np.hypot(forward, lateral))
        odom[2] += (yaw - pyaw) + odometry_yaw_bias_rad_per_m * distance
        odom[0] += odometry_scale * (np.cos(odom[2]) * forward - np.sin(odom[2]) * lateral)
        odom[1] += odometry_scale * (np.sin(odom[2]) * forward + np.cos(odom[2]) * lateral)
        previous = (x, y, yaw)
        scene.set_pose((x, y), yaw, {"neck_pitch": -0.25})
        rgb, depth = scene.camera.render(d)
        assert depth is not None
        camera_position, camera_rotation = optical_pose(m, d, scene.camera.camera)
        world_from_camera = se3.from_rotation_translation(camera_rotation, camera_position)
        base = se3.from_rotation_translation(d.site_xmat[base_site].reshape(3, 3), d.site_xpos[base_site])
        base_from_camera = se3.inverse(base) @ world_from_camera
        stamp = (i + 1) * frame_period_ns
        if noise is not None and noise.enabled:
            rgb, depth = apply_camera_noise(rgb, depth, scene.intrinsics.matrix(), stamp, noise, None)
        yield PathFrame(stamp, depth, world_from_camera, planar(*odom) @ base_from_camera)
    mujoco.mj_kinematics(m, d)
