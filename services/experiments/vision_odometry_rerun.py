"""SLAM re-run on a recording of the closed loop with a *corrupted* base odometry.

The simulator's planar odometry is exact (it reads the base's slide joints), so the live run
shows what vision does to a perfect prediction, not how much it corrects a real one. Here the
recorded depth frames, calibration and ``sim/tf`` go through the same
:class:`~services.vision.slam.tracker.RgbdSlam` again, with the recorded odometry's increments
made ``scale`` too long and turned by ``yaw_bias_rad_per_m`` per metre walked (wheel slip and a
heading drift of a real base), and both SLAM and the corrupted odometry alone are scored against
the truth. Seeded: the corruption is deterministic, the camera noise is the recording's.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from schemas.foxglove import CameraCalibration, CompressedImage, FrameTransforms, RawImage
from schemas.registry import topic
from schemas.robot import Odometry
from services.experiments.harness import read_recording
from services.vision.frame_inputs import CameraOdometry, depth_from, intrinsics_from, pose_matrix
from services.vision.slam import se3
from services.vision.slam.tracker import RgbdSlam


def _planar(pose: np.ndarray) -> tuple[float, float, float]:
    return float(pose[0, 3]), float(pose[1, 3]), float(np.arctan2(pose[1, 0], pose[0, 0]))


def corrupt_odometry(messages: list[Odometry], scale: float, yaw_bias_rad_per_m: float) -> list[Odometry]:
    """The same messages with each increment's translation scaled and a heading error added."""
    out = []
    x = y = yaw = 0.0
    previous = None
    for message in messages:
        px, py, pyaw = _planar(pose_matrix(message.pose))
        if previous is None:
            x, y, yaw = px, py, pyaw
        else:
            qx, qy, qyaw = previous
            c, s = np.cos(qyaw), np.sin(qyaw)
            forward, lateral = c * (px - qx) + s * (py - qy), -s * (px - qx) + c * (py - qy)
            distance = float(np.hypot(forward, lateral))
            yaw += (pyaw - qyaw + np.pi) % (2 * np.pi) - np.pi + yaw_bias_rad_per_m * distance
            x += scale * (np.cos(yaw) * forward - np.sin(yaw) * lateral)
            y += scale * (np.sin(yaw) * forward + np.cos(yaw) * lateral)
        previous = (px, py, pyaw)
        pose = message.pose.model_copy(
            update={
                "position": message.pose.position.model_copy(update={"x": x, "y": y}),
                "orientation": message.pose.orientation.model_copy(
                    update={"x": 0.0, "y": 0.0, "z": float(np.sin(yaw / 2)), "w": float(np.cos(yaw / 2))}
                ),
            }
        )
        out.append(message.model_copy(update={"pose": pose}))
    return out


ODOM = topic("sim/odom").name
TF = topic("sim/tf").name
DEPTH = topic("sim/camera/depth").name
INFO = topic("sim/camera/info").name
TRUTH = topic("truth/{entity}").name
"""The topics read back (looked up in the registry, so a misspelt one fails at import)."""


def rerun(path: Path, scale: float = 1.03, yaw_bias_rad_per_m: float = 0.02) -> dict[str, Any]:
    """Drift [%] of SLAM and of the corrupted odometry alone over the recorded path."""
    odometry: list[Odometry] = []
    transforms: list[FrameTransforms] = []
    depth: dict[int, CompressedImage | RawImage] = {}
    info: dict[int, CameraCalibration] = {}
    truth_camera: list[tuple[int, np.ndarray]] = []
    truth_base: list[tuple[int, np.ndarray]] = []
    for item in read_recording(path, {ODOM, TF, DEPTH, INFO, TRUTH}):
        m: Any = item.message
        if item.topic == ODOM:
            odometry.append(m)
        elif item.topic == TF:
            transforms.append(m)
        elif item.topic == DEPTH:
            depth[m.header.stamp_ns] = m
        elif item.topic == INFO:
            info[m.header.stamp_ns] = m
        elif item.param == "camera":
            truth_camera.append((m.header.stamp_ns, pose_matrix(m.pose)))
        elif item.param == "base":
            truth_base.append((m.header.stamp_ns, pose_matrix(m.pose)))
    odometry.sort(key=lambda o: o.header.stamp_ns)
    truth_camera.sort(key=lambda s: s[0])
    truth_base.sort(key=lambda s: s[0])
    corrupted = corrupt_odometry(odometry, scale, yaw_bias_rad_per_m)
    poses = CameraOdometry(keep=1_000_000)
    for o in corrupted:
        poses.add_odometry(o)
    for t in transforms:
        poses.add_transforms(t)
    map_from_world = se3.inverse(truth_base[0][1])
    cam_stamps = np.array([s for s, _ in truth_camera])
    cam_positions = np.array([(map_from_world @ p)[:3, 3] for _, p in truth_camera])
    slam = RgbdSlam()
    slam_errors, odometry_errors = [], []
    for stamp in sorted(set(depth) & set(info)):
        intrinsics = intrinsics_from(info[stamp])
        if isinstance(intrinsics, str):
            continue
        image = depth_from(depth[stamp], intrinsics)
        odom_from_camera = poses.at(stamp)
        if isinstance(image, str) or isinstance(odom_from_camera, str):
            continue
        estimate = slam.update(stamp, image, intrinsics, odom_from_camera)
        truth = np.array([np.interp(stamp, cam_stamps, cam_positions[:, i]) for i in range(3)])
        slam_errors.append(float(np.linalg.norm(estimate.map_from_camera[:3, 3] - truth)))
        odometry_errors.append(float(np.linalg.norm(odom_from_camera[:3, 3] - truth)))
    base_xy = np.array([p[:2, 3] for _, p in truth_base])
    travelled = float(np.sum(np.linalg.norm(np.diff(base_xy, axis=0), axis=1)))
    if not slam_errors:
        raise ValueError(f"{path}: no usable depth frame with odometry to re-run SLAM on")
    return {
        "drift_pct": round(100 * slam_errors[-1] / travelled, 3),
        "odometry_drift_pct": round(100 * odometry_errors[-1] / travelled, 3),
        "max_error_mm": round(1000 * max(slam_errors), 2),
        "odometry_scale": scale,
        "odometry_yaw_bias_rad_per_m": yaw_bias_rad_per_m,
        "frames": len(slam_errors),
        "keyframes": slam.keyframes,
    }
