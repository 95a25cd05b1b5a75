"""Seeded head-camera views of the room for evaluating the can detector against ground truth.

No bus and no physics: the planar-base robot is placed by setting its base joints, the head and
eyes are turned by setting their joints so that a target appears at a chosen pixel, and
``mj_kinematics`` puts everything where it belongs. The can's ground truth is its site (centre)
and body orientation, expressed in the head camera's optical frame (OpenCV: z forward, x right,
y down).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.optimize import least_squares

from services.camera.noise import apply_camera_noise
from services.camera.noise_config import CameraNoiseConfig
from services.sim.camera import HeadCamera, optical_pose
from services.sim.physics import Simulation
from sim import layout as L
from sim.distractors import DISTRACTOR_BODIES
from sim.scene import SceneConfig
from sim.world import CAN_BODY

GAZE_JOINTS = ("neck_pitch", "neck_yaw", "eyes_tilt", "eyes_version")
HIDDEN_CAN_Z_M = -1.0
"""Where a can is put to take it out of every view: under the floor [m]."""


@dataclass(frozen=True)
class GroundTruth:
    """Pose of a can in the optical frame: ``rotation`` (3, 3), ``position`` (3,) [m]."""

    rotation: np.ndarray
    position: np.ndarray

    @property
    def distance_m(self) -> float:
        return float(np.linalg.norm(self.position))


FRAME_PERIOD_NS = 66_666_667
"""The stamps given to successive noisy frames (15 Hz): each frame draws its own noise."""


class EvaluationRig:
    """The room (planar base; distractor cans if ``distractors``) and its head camera, 640x480.

    ``noise``: the camera's noise model applied to every :meth:`render` (``None``: noise-free
    renders); frame ``i`` gets the stamp ``i`` x :data:`FRAME_PERIOD_NS`, so the noise depends on
    the model's seed and the frame's order only. The robot is placed kinematically (still: no blur).
    """

    def __init__(
        self,
        distractors: bool = False,
        width: int = 640,
        height: int = 480,
        texture_seed: int = 0,
        noise: CameraNoiseConfig | None = None,
    ) -> None:
        self.noise = noise
        self.frames_rendered = 0
        self.sim = Simulation(SceneConfig(base_mode="planar", distractor_cans=distractors, texture_seed=texture_seed))
        self.model, self.data = self.sim.model, self.sim.data
        self.camera = HeadCamera(self.model, width, height)
        self.intrinsics = self.camera.intrinsics
        m = self.model
        self._base = [m.jnt_qposadr[m.joint(n).id] for n in ("base_x", "base_y", "base_yaw")]
        self._gaze = np.array([m.jnt_qposadr[m.joint(n).id] for n in GAZE_JOINTS])
        self._gaze_limits = np.array([m.jnt_range[m.joint(n).id] for n in GAZE_JOINTS])
        self.can_names = (CAN_BODY, *(DISTRACTOR_BODIES if distractors else ()))
        self._home = self.data.qpos.copy()

    def close(self) -> None:
        self.camera.close()

    # -- placing things --------------------------------------------------------------------
    def reset(self) -> None:
        self.data.qpos[:] = self._home
        mujoco.mj_kinematics(self.model, self.data)

    def place_robot(self, x_m: float, y_m: float, yaw_rad: float) -> None:
        """Robot base at world ``x_m``, ``y_m`` [m], heading ``yaw_rad`` [rad] about world +z."""
        self.data.qpos[self._base] = [x_m, y_m, yaw_rad]  # the start stance is the origin
        mujoco.mj_kinematics(self.model, self.data)

    def place_can(
        self, name: str, xy: tuple[float, float] | None, yaw_rad: float, z_bottom_m: float = L.DESK_TOP_Z
    ) -> None:
        """Stand can body ``name`` upright at world ``xy`` [m] turned ``yaw_rad`` about +z; ``None``: hide it."""
        joint = self.model.body(name).jntadr[0]
        adr = self.model.jnt_qposadr[joint]
        position = [0.0, 0.0, HIDDEN_CAN_Z_M] if xy is None else [xy[0], xy[1], z_bottom_m + L.CAN_HEIGHT / 2]
        self.data.qpos[adr : adr + 7] = [*position, np.cos(yaw_rad / 2), 0.0, 0.0, np.sin(yaw_rad / 2)]
        mujoco.mj_kinematics(self.model, self.data)

    def look_at(self, target_world: np.ndarray, pixel: tuple[float, float]) -> float:
        """Turn neck and eyes so that ``target_world`` (3,) [m] appears at ``pixel`` (x, y); the
        remaining error [px]. The neck does most of the turning (the eyes are penalised)."""
        k = self.intrinsics

        def residual(q: np.ndarray) -> np.ndarray:
            self.data.qpos[self._gaze] = q
            mujoco.mj_kinematics(self.model, self.data)
            mujoco.mj_camlight(self.model, self.data)
            p = self.truth_point(target_world)
            if p[2] <= 1e-3:
                return np.array([1e3, 1e3, 0.0, 0.0])
            u, v = k.fx * p[0] / p[2] + k.cx, k.fy * p[1] / p[2] + k.cy
            return np.array([(u - pixel[0]) / 50.0, (v - pixel[1]) / 50.0, 0.05 * q[2], 0.05 * q[3]])

        fit = least_squares(residual, np.zeros(4), bounds=(self._gaze_limits[:, 0], self._gaze_limits[:, 1]))
        residual(fit.x)
        return float(50.0 * np.hypot(*fit.fun[:2]))

    # -- reading things --------------------------------------------------------------------
    def camera_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """World position (3,) [m] and rotation (3, 3) of the optical frame."""
        mujoco.mj_camlight(self.model, self.data)
        return optical_pose(self.model, self.data)

    def truth_point(self, world: np.ndarray) -> np.ndarray:
        position, rotation = self.camera_pose()
        return rotation.T @ (np.asarray(world, float) - position)

    def truth(self, name: str = CAN_BODY) -> GroundTruth:
        """Pose of can ``name`` (its site is its centre) in the optical frame."""
        position, rotation = self.camera_pose()
        site = self.data.site_xpos[self.model.site(name).id]
        body_rotation = self.data.xmat[self.model.body(name).id].reshape(3, 3)
        return GroundTruth(rotation.T @ body_rotation, rotation.T @ (site - position))

    def in_view(self, name: str, margin_px: float = 0.0) -> bool:
        """Whether the centre of can ``name`` projects inside the image (by ``margin_px``) in front."""
        p = self.truth(name).position
        k = self.intrinsics
        if p[2] <= 0.05:
            return False
        u, v = k.fx * p[0] / p[2] + k.cx, k.fy * p[1] / p[2] + k.cy
        return bool(margin_px <= u <= k.width - 1 - margin_px and margin_px <= v <= k.height - 1 - margin_px)

    def render(self) -> tuple[np.ndarray, np.ndarray]:
        mujoco.mj_forward(self.model, self.data)
        rgb, depth = self.camera.render(self.data)
        assert depth is not None
        stamp_ns = self.frames_rendered * FRAME_PERIOD_NS
        self.frames_rendered += 1
        if self.noise is None:
            return rgb, depth
        return apply_camera_noise(rgb, depth, self.intrinsics.matrix(), stamp_ns, self.noise)


@dataclass(frozen=True)
class CanView:
    """A seeded view: robot base ``stance`` (world), the can's yaw ``can_yaw_rad`` about world +z,
    the pixel ``target_px`` the can's centre is brought to, and the intended ``distance_m``."""

    stance: L.Stance
    can_yaw_rad: float
    target_px: tuple[float, float]
    distance_m: float


def robot_clear_of_desk(x_m: float, y_m: float, clearance_m: float = 0.13) -> bool:
    """Whether a robot base at ``x_m``, ``y_m`` [m] stands outside the desk by ``clearance_m``."""
    (cx, cy), (sx, sy) = L.DESK_CENTRE, L.DESK_SIZE
    return abs(x_m - cx) > sx / 2 + clearance_m or abs(y_m - cy) > sy / 2 + clearance_m


def seeded_can_views(
    n_views: int, seed: int, distance_m: tuple[float, float] = (0.5, 1.2), bearing_deg: float = 75.0
) -> list[CanView]:
    """``n_views`` views of the can from ``distance_m`` [m] (camera to can centre), the robot on the
    near side of the desk within ±``bearing_deg`` of facing +x, the can turned at random (so every
    side of its label is seen), its centre at a random pixel of the central 60 % of the image."""
    rng = np.random.default_rng(seed)
    views: list[CanView] = []
    camera_height = 0.985 - (L.DESK_TOP_Z + L.CAN_HEIGHT / 2)  # camera above the can's centre [m], head level
    while len(views) < n_views:
        distance = float(rng.uniform(*distance_m))
        bearing = np.deg2rad(rng.uniform(-bearing_deg, bearing_deg))
        horizontal = np.sqrt(max(distance**2 - camera_height**2, 0.05**2)) + 0.07  # camera is 7 cm ahead of the base
        x = L.CAN_XY[0] - horizontal * np.cos(bearing)
        y = L.CAN_XY[1] - horizontal * np.sin(bearing)
        if not robot_clear_of_desk(x, y):
            continue
        yaw = float(bearing + rng.normal(0.0, np.deg2rad(10)))
        target = (float(rng.uniform(0.2, 0.8) * 640), float(rng.uniform(0.2, 0.8) * 480))
        views.append(CanView(L.Stance(float(x), float(y), yaw), float(rng.uniform(0, 2 * np.pi)), target, distance))
    return views


def seeded_empty_views(n_views: int, seed: int) -> list[tuple[L.Stance, tuple[float, float]]]:
    """Robot stances in the room with a head direction ``(neck_pitch, neck_yaw)`` [rad]: where to
    look when the can must not be in view (the caller checks that it is not)."""
    rng = np.random.default_rng(seed)
    out: list[tuple[L.Stance, tuple[float, float]]] = []
    (x0, x1), (y0, y1) = L.ROOM_X, L.ROOM_Y
    while len(out) < n_views:
        x, y = float(rng.uniform(x0 + 0.5, x1 - 0.5)), float(rng.uniform(y0 + 0.5, y1 - 0.5))
        if not robot_clear_of_desk(x, y, 0.3):
            continue
        out.append(
            (
                L.Stance(x, y, float(rng.uniform(-np.pi, np.pi))),
                (float(rng.uniform(-0.3, 0.38)), float(rng.uniform(-0.8, 0.8))),
            )
        )
    return out


def stage_can_view(rig: EvaluationRig, view: CanView) -> float:
    """Put the robot, can and gaze of ``view`` in ``rig``; the gaze error [px]."""
    rig.reset()
    rig.place_robot(view.stance.x, view.stance.y, view.stance.yaw)
    rig.place_can(CAN_BODY, L.CAN_XY, view.can_yaw_rad)
    return rig.look_at(rig.data.site_xpos[rig.model.site(CAN_BODY).id].copy(), view.target_px)


def set_head(rig: EvaluationRig, neck_pitch: float, neck_yaw: float) -> None:
    """Set the neck joints [rad] (eyes straight)."""
    m = rig.model
    for name, value in (("neck_pitch", neck_pitch), ("neck_yaw", neck_yaw), ("eyes_tilt", 0.0), ("eyes_version", 0.0)):
        rig.data.qpos[m.jnt_qposadr[m.joint(name).id]] = value
    mujoco.mj_kinematics(rig.model, rig.data)
