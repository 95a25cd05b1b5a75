"""Seeded head-camera views of the user's forearm (and of the room without the user).

For recording the template and for evaluating against ground truth without the bus: the robot
on its planar base is put (kinematics only) where its head camera sees the ``user_forearm`` site
from a chosen distance and bearing, the neck aims the camera at it, and the user's shoulder
hinge (``user_shoulder``, the raise-arm experiment's joint) sets how far the arm is raised.
Ground truth is the site's frame in the camera's optical frame, ``T_camera_forearm``.
"""

from __future__ import annotations

import mujoco
import numpy as np

from services.sim.camera import optical_pose
from services.vision.forearm.point_cloud import invert_transform, make_transform
from services.vision.marker_views import NECK_AIM_JOINTS, MarkerScene

FOREARM_SITE = "user_forearm"
SHOULDER_JOINT = "user_shoulder"
ARM_BODY = "user_right_arm"
PEOPLE_GEOM_PREFIXES = ("user", "hmd", "partner")
"""The user's and the partners' geoms (chairs included) are named so; the static ones are fused into
the world body."""


class ForearmScene(MarkerScene):
    """:class:`~services.vision.marker_views.MarkerScene` plus the user's forearm and shoulder."""

    def __init__(self, width: int = 640, height: int = 480) -> None:
        super().__init__(width, height)
        self._forearm = self.model.site(FOREARM_SITE).id
        self._shoulder = int(self.model.jnt_qposadr[self.model.joint(SHOULDER_JOINT).id])

    def set_shoulder(self, angle_rad: float) -> None:
        """The user's right shoulder hinge [rad] (about the user's lateral axis; negative raises the
        arm: −0.6 lifts the mid forearm by ~15 cm); kinematics only."""
        self.data.qpos[self._shoulder] = angle_rad
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)

    def forearm_world(self) -> np.ndarray:
        """``T_world_forearm`` (4, 4) of the ``user_forearm`` site."""
        return make_transform(self.data.site_xmat[self._forearm].reshape(3, 3), self.data.site_xpos[self._forearm])

    def camera_world(self) -> np.ndarray:
        """``T_world_camera`` (4, 4) of the head camera's optical frame."""
        position, rotation = optical_pose(self.model, self.data, self.camera.camera)
        return make_transform(rotation, position)

    def forearm_in_camera(self) -> np.ndarray:
        """Truth: ``T_camera_forearm`` (4, 4)."""
        return invert_transform(self.camera_world()) @ self.forearm_world()

    def neck(self) -> dict[str, float]:
        """The current neck joint angles [rad]."""
        return {n: float(self.data.qpos[self._qpos[n]]) for n in ("neck_pitch", "neck_roll", "neck_yaw")}

    def base(self) -> tuple[tuple[float, float], float]:
        """The base position (x, y) [m] and heading [rad] in the world."""
        q = self.data.qpos
        return (float(q[self._qpos["base_x"]]), float(q[self._qpos["base_y"]])), float(q[self._qpos["base_yaw"]])

    def project_world(self, point_world: np.ndarray) -> np.ndarray:
        """Image position (2,) [px] of a world point (3,) [m] (NaN behind the camera)."""
        local = invert_transform(self.camera_world())
        p = local[:3, :3] @ point_world + local[:3, 3]
        if p[2] <= 0:
            return np.full(2, np.nan)
        uv = self.intrinsics.matrix() @ p
        return uv[:2] / uv[2]

    def aim_at_point(
        self, point_world: np.ndarray, target_px: np.ndarray, neck_roll: float, iterations: int = 8
    ) -> None:
        """Turn neck yaw and pitch (Gauss-Newton, finite differences) so ``point_world`` (3,) [m]
        images at ``target_px`` (2,) [px], the neck rolled by ``neck_roll`` [rad]."""
        angles = {"neck_yaw": 0.0, "neck_pitch": 0.0, "neck_roll": neck_roll}
        base, yaw = self.base()
        step = 1e-4
        for _ in range(iterations):
            self.set_pose(base, yaw, angles)
            centre = self.project_world(point_world)
            if not np.all(np.isfinite(centre)):
                break
            jacobian = np.zeros((2, 2))
            for j, name in enumerate(NECK_AIM_JOINTS):
                self.set_pose(base, yaw, dict(angles, **{name: angles[name] + step}))
                jacobian[:, j] = (self.project_world(point_world) - centre) / step
            delta = np.linalg.lstsq(jacobian, target_px - centre, rcond=None)[0]
            for j, name in enumerate(NECK_AIM_JOINTS):
                lo, hi = self._limits[name]
                angles[name] = float(np.clip(angles[name] + delta[j], lo, hi))
        self.set_pose(base, yaw, angles)

    def people_points_world(self, prefixes: tuple[str, ...] = PEOPLE_GEOM_PREFIXES) -> np.ndarray:
        """Centres of the geoms whose names start with ``prefixes`` (M, 3) [m] (default: the user and
        the partners of the placing set-up, chairs included): what must stay out of a view
        "without anyone's arm"."""
        names = [self.model.geom(g).name for g in range(self.model.ngeom)]
        ids = [g for g, name in enumerate(names) if name.startswith(prefixes)]
        return self.data.geom_xpos[ids].copy()


def view_forearm_from(
    scene: ForearmScene, distance_m: float, bearing_rad: float, target_px: np.ndarray, neck_roll_rad: float = 0.0
) -> float:
    """Put the camera ``distance_m`` [m] from the ``user_forearm`` site, ``bearing_rad`` [rad] off
    the user's forward direction (about world z; positive towards the user's left), and aim the
    neck so the site images at ``target_px`` (2,) [px]. Returns the camera-site distance [m]
    after aiming (the neck's offset makes it differ slightly from ``distance_m``)."""
    forearm = scene.forearm_world()
    forward = forearm[:2, 0] / np.linalg.norm(forearm[:2, 0])
    c, s = np.cos(bearing_rad), np.sin(bearing_rad)
    direction = np.array([c * forward[0] - s * forward[1], s * forward[0] + c * forward[1]])
    scene.set_pose((0.0, 0.0), 0.0, {})
    camera_position = scene.camera_world()[:3, 3]
    forward_offset = float(np.hypot(*camera_position[:2]))
    height = forearm[2, 3] - camera_position[2]
    horizontal = np.sqrt(max(distance_m**2 - height**2, 0.01))
    camera_xy = forearm[:2, 3] + horizontal * direction
    yaw = float(np.arctan2(-direction[1], -direction[0]))
    base_xy = camera_xy - forward_offset * np.array([np.cos(yaw), np.sin(yaw)])
    scene.set_pose((float(base_xy[0]), float(base_xy[1])), yaw, {})
    scene.aim_at_point(forearm[:3, 3], np.asarray(target_px, float), neck_roll=neck_roll_rad)
    return float(np.linalg.norm(scene.forearm_in_camera()[:3, 3]))


def place_facing_forearm(
    scene: ForearmScene,
    rng: np.random.Generator,
    distance_m: tuple[float, float],
    bearing_deg: float,
    target_box: tuple[float, float] = (0.3, 0.7),
) -> float:
    """A seeded view of the forearm: the camera ``distance_m`` (range, uniform) [m] from the
    ``user_forearm`` site, off the user's forward direction by up to ``bearing_deg`` [deg] either
    side, the site imaged within ``target_box`` (fractions of the image) with up to ±5° of neck
    roll. Returns the camera-site distance [m]."""
    bearing = float(np.deg2rad(rng.uniform(-bearing_deg, bearing_deg)))
    distance = float(rng.uniform(*distance_m))
    w, h = scene.intrinsics.width, scene.intrinsics.height
    target = np.array([rng.uniform(*target_box) * w, rng.uniform(*target_box) * h])
    roll = float(np.deg2rad(rng.uniform(-5.0, 5.0)))
    return view_forearm_from(scene, distance, bearing, target, roll)


def people_in_frustum(
    scene: ForearmScene, margin_px: float = 80.0, prefixes: tuple[str, ...] = PEOPLE_GEOM_PREFIXES
) -> bool:
    """Any of the people's geom centres in front of the camera and within ``margin_px`` of the image."""
    w, h = scene.intrinsics.width, scene.intrinsics.height
    for point in scene.people_points_world(prefixes):
        uv = scene.project_world(point)
        if np.all(np.isfinite(uv)) and -margin_px <= uv[0] <= w + margin_px and -margin_px <= uv[1] <= h + margin_px:
            return True
    return False


def place_without_people(scene: ForearmScene, rng: np.random.Generator, max_tries: int = 300) -> None:
    """A seeded view of the room in which neither the user nor a partner (chairs included) is in
    the frustum: the partners' arms are forearms too (the same geometry as the user's)."""
    for _ in range(max_tries):
        xy = (float(rng.uniform(-1.5, 3.5)), float(rng.uniform(-2.0, 1.6)))
        yaw = float(rng.uniform(-np.pi, np.pi))
        neck = {"neck_pitch": float(rng.uniform(-0.6, 0.3)), "neck_yaw": float(rng.uniform(-0.6, 0.6))}
        scene.set_pose(xy, yaw, neck)
        if not people_in_frustum(scene):
            return
    raise RuntimeError(f"no view without people found in {max_tries} tries")
