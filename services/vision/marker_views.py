"""Seeded head-camera views of the HMD marker (and views without it), rendered from the scene.

For evaluating the marker pipeline against ground truth without the bus: the robot on its
planar base is put (kinematics only, no physics) where its head camera sees the marker at a
chosen distance and bearing, the neck aims the camera so the marker lands at a chosen pixel,
and :class:`~services.sim.camera.HeadCamera` renders the frame. Ground truth is the scene's
``hmd_marker`` site (ArUco's marker frame) expressed in the camera's optical frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from services.sim.camera import HeadCamera, Intrinsics, optical_pose
from sim.people import MARKER_SIDE_M
from sim.scene import SceneConfig, build_scene

MARKER_SITE = "hmd_marker"
NECK_AIM_JOINTS = ("neck_yaw", "neck_pitch")


@dataclass(frozen=True)
class MarkerView:
    """One rendered frame: ``rgb`` (H, W, 3) uint8, ``depth`` (H, W) float32 [m], the truth
    ``marker_rotation`` (3, 3) and ``marker_position_m`` (3,) [m] in the optical frame, and
    ``marker_visible`` (all four corners in front of the camera and inside the image)."""

    rgb: np.ndarray
    depth: np.ndarray
    marker_rotation: np.ndarray
    marker_position_m: np.ndarray
    marker_visible: bool


class MarkerScene:
    """The scene with the robot on a planar base and its head camera (call :meth:`close`)."""

    def __init__(self, width: int = 640, height: int = 480, scene: SceneConfig | None = None) -> None:
        cfg = scene or SceneConfig(base_mode="planar")
        if cfg.base_mode != "planar":
            raise ValueError(
                f"MarkerScene places the robot by its planar base joints: needs base_mode='planar', got {cfg.base_mode!r}"
            )
        self.model = build_scene(cfg)
        self.data = mujoco.MjData(self.model)
        mujoco.mj_forward(self.model, self.data)
        self.camera = HeadCamera(self.model, width, height)
        self._site = self.model.site(MARKER_SITE).id
        self._qpos = {n: int(self.model.jnt_qposadr[self.model.joint(n).id]) for n in ("base_x", "base_y", "base_yaw")}
        self._qpos |= {
            n: int(self.model.jnt_qposadr[self.model.joint(n).id]) for n in ("neck_pitch", "neck_roll", "neck_yaw")
        }
        self._limits = {n: tuple(self.model.jnt_range[self.model.joint(n).id]) for n in NECK_AIM_JOINTS}

    @property
    def intrinsics(self) -> Intrinsics:
        return self.camera.intrinsics

    def marker_world(self) -> tuple[np.ndarray, np.ndarray]:
        """The marker site's world position (3,) [m] and rotation (3, 3)."""
        return self.data.site_xpos[self._site].copy(), self.data.site_xmat[self._site].reshape(3, 3).copy()

    def marker_in_camera(self) -> tuple[np.ndarray, np.ndarray]:
        """Truth: the marker's rotation (3, 3) and position (3,) [m] in the optical frame."""
        camera_position, camera_rotation = optical_pose(self.model, self.data, self.camera.camera)
        marker_position, marker_rotation = self.marker_world()
        return camera_rotation.T @ marker_rotation, camera_rotation.T @ (marker_position - camera_position)

    def marker_corners_px(self) -> np.ndarray:
        """Image positions (4, 2) [px] of the marker's corners (NaN behind the camera)."""
        rotation, position = self.marker_in_camera()
        half = MARKER_SIDE_M / 2
        local = np.array([[-half, half, 0], [half, half, 0], [half, -half, 0], [-half, -half, 0]])
        points = position + local @ rotation.T
        projected = points @ self.intrinsics.matrix().T
        pixels = projected[:, :2] / projected[:, 2:]
        pixels[points[:, 2] <= 0] = np.nan
        return pixels

    def marker_visible(self) -> bool:
        corners = self.marker_corners_px()
        w, h = self.intrinsics.width, self.intrinsics.height
        return bool(np.all(np.isfinite(corners)) and np.all((corners >= 0) & (corners <= [w - 1, h - 1])))

    def marker_in_frustum(self, margin_px: float = 20.0) -> bool:
        """Any part of the marker in front of the camera and within ``margin_px`` of the image."""
        corners = self.marker_corners_px()
        if not np.all(np.isfinite(corners)):
            return bool(np.any(np.isfinite(corners)))
        w, h = self.intrinsics.width, self.intrinsics.height
        lo, hi = corners.min(axis=0), corners.max(axis=0)
        return bool(hi[0] >= -margin_px and lo[0] <= w + margin_px and hi[1] >= -margin_px and lo[1] <= h + margin_px)

    def set_pose(self, base_xy: tuple[float, float], base_yaw: float, neck: dict[str, float]) -> None:
        """Put the base at ``base_xy`` [m] (world) heading ``base_yaw`` [rad] and the neck joints at
        ``neck`` [rad]; kinematics only."""
        q = self.data.qpos
        q[self._qpos["base_x"]], q[self._qpos["base_y"]], q[self._qpos["base_yaw"]] = base_xy[0], base_xy[1], base_yaw
        for name in ("neck_pitch", "neck_roll", "neck_yaw"):
            q[self._qpos[name]] = neck.get(name, 0.0)
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)

    def aim_at_marker(self, target_px: np.ndarray, neck_roll: float, iterations: int = 8) -> None:
        """Turn neck yaw and pitch (Gauss-Newton, finite differences) so the marker centre images
        at ``target_px`` (2,) [px], the neck rolled by ``neck_roll`` [rad]."""
        angles = {"neck_yaw": 0.0, "neck_pitch": 0.0, "neck_roll": neck_roll}
        base = (self.data.qpos[self._qpos["base_x"]], self.data.qpos[self._qpos["base_y"]])
        yaw = float(self.data.qpos[self._qpos["base_yaw"]])
        step = 1e-4
        for _ in range(iterations):
            self.set_pose(base, yaw, angles)
            centre = self._marker_centre_px()
            jacobian = np.zeros((2, 2))
            for j, name in enumerate(NECK_AIM_JOINTS):
                nudged = dict(angles, **{name: angles[name] + step})
                self.set_pose(base, yaw, nudged)
                jacobian[:, j] = (self._marker_centre_px() - centre) / step
            delta = np.linalg.lstsq(jacobian, target_px - centre, rcond=None)[0]
            for j, name in enumerate(NECK_AIM_JOINTS):
                lo, hi = self._limits[name]
                angles[name] = float(np.clip(angles[name] + delta[j], lo, hi))
        self.set_pose(base, yaw, angles)

    def _marker_centre_px(self) -> np.ndarray:
        _, position = self.marker_in_camera()
        projected = self.intrinsics.matrix() @ position
        return projected[:2] / projected[2]

    def render(self) -> MarkerView:
        rgb, depth = self.camera.render(self.data)
        assert depth is not None
        rotation, position = self.marker_in_camera()
        return MarkerView(rgb, depth, rotation, position, self.marker_visible())

    def close(self) -> None:
        self.camera.close()


def place_facing_marker(
    scene: MarkerScene, rng: np.random.Generator, distance_m: tuple[float, float], bearing_deg: float
) -> None:
    """A seeded view of the marker: the camera ``distance_m`` (range, uniform) [m] from it, off its
    normal by up to ``bearing_deg`` [deg] either side, the marker imaged within the central
    60 % of the image, the neck rolled up to ±8°."""
    marker_position, marker_rotation = scene.marker_world()
    normal_xy = marker_rotation[:2, 2] / np.linalg.norm(marker_rotation[:2, 2])
    bearing = np.deg2rad(rng.uniform(-bearing_deg, bearing_deg))
    c, s = np.cos(bearing), np.sin(bearing)
    direction = np.array([c * normal_xy[0] - s * normal_xy[1], s * normal_xy[0] + c * normal_xy[1]])
    distance = rng.uniform(*distance_m)
    scene.set_pose((0.0, 0.0), 0.0, {})
    camera_position, _ = optical_pose(scene.model, scene.data, scene.camera.camera)
    forward_offset = float(np.hypot(*camera_position[:2]))  # camera ahead of the base origin [m]
    height = marker_position[2] - camera_position[2]
    horizontal = np.sqrt(max(distance**2 - height**2, 0.01))
    camera_xy = marker_position[:2] + horizontal * direction
    yaw = float(np.arctan2(-direction[1], -direction[0]))
    base_xy = camera_xy - forward_offset * np.array([np.cos(yaw), np.sin(yaw)])
    scene.set_pose((float(base_xy[0]), float(base_xy[1])), yaw, {})
    w, h = scene.intrinsics.width, scene.intrinsics.height
    target = np.array([rng.uniform(0.2, 0.8) * w, rng.uniform(0.2, 0.8) * h])
    scene.aim_at_marker(target, neck_roll=float(np.deg2rad(rng.uniform(-8.0, 8.0))))


def place_without_marker(scene: MarkerScene, rng: np.random.Generator, max_tries: int = 200) -> None:
    """A seeded view of the room in which no part of the marker is in the camera's frustum."""
    for _ in range(max_tries):
        xy = (float(rng.uniform(-1.5, 3.5)), float(rng.uniform(-2.0, 1.6)))
        yaw = float(rng.uniform(-np.pi, np.pi))
        neck = {"neck_pitch": float(rng.uniform(-0.4, 0.3)), "neck_yaw": float(rng.uniform(-0.6, 0.6))}
        scene.set_pose(xy, yaw, neck)
        if not scene.marker_in_frustum():
            return
    raise RuntimeError(f"no view without the marker found in {max_tries} tries")
