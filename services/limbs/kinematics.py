"""Forward kinematics of the simulated iCub for the controllers: site positions, Jacobians, eye frames.

The controllers use the same MuJoCo model the sim builds (the robot on the planar base at
``sim.layout.ACTOR_STANCE``, facing the round table), but never step it: only ``mj_kinematics``
on their own ``MjData``. Points are in the *chest frame at rest* of
:mod:`services.motion.scene_geometry` (origin on the torso's yaw axis at shoulder height, x forward,
y left, z up) [m]; since the stance faces world +x the chest frame is the world frame shifted.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import mujoco
import numpy as np

from services.motion.scene_geometry import world_to_chest
from services.sim.physics import Simulation
from sim import layout as L
from sim.joints import HOME_POSTURE
from sim.scene import SceneConfig

WRIST_SITE = "r_wrist_ft"
"""The site the arm controller moves: the right wrist's force/torque sensor frame."""
EYES_BODY = "eyes_tilt_link"
"""The body whose frame (eye joints at zero) the eye angles are measured in: z forward, y up, x left."""


class RobotKinematics:
    """The iCub's kinematic chain at ``ACTOR_STANCE`` (planar base at rest).

    ``joint_limits`` (name → (low, high) [rad]) are the model's ranges.
    """

    def __init__(self) -> None:
        if abs(L.ACTOR_STANCE.yaw) > 1e-12:
            raise ValueError("RobotKinematics assumes ACTOR_STANCE faces world +x (yaw 0)")
        sim = Simulation(SceneConfig.at(L.ACTOR_STANCE, base_mode="planar"))
        self.model = sim.model
        self.data = mujoco.MjData(self.model)
        self.joint_limits = dict(sim.joint_limits)
        self._chest_origin_world = -world_to_chest(np.zeros(3))
        self.reset()

    def fork(self) -> RobotKinematics:
        """The same model with a private ``MjData`` at home: for a thread of its own (one ``MjData``
        must never be used by two threads at once)."""
        other = object.__new__(RobotKinematics)
        other.model = self.model
        other.data = mujoco.MjData(self.model)
        other.joint_limits = self.joint_limits
        other._chest_origin_world = self._chest_origin_world
        other.reset()
        return other

    def reset(self) -> None:
        """Every joint at the home posture (:data:`sim.joints.HOME_POSTURE`, others at 0)."""
        self.data.qpos[:] = self.model.qpos0
        self.set_joints(HOME_POSTURE)

    def qpos_address(self, joints: Sequence[str]) -> np.ndarray:
        return np.array([self.model.jnt_qposadr[self.model.joint(j).id] for j in joints])

    def dof_address(self, joints: Sequence[str]) -> np.ndarray:
        return np.array([self.model.jnt_dofadr[self.model.joint(j).id] for j in joints])

    def limits(self, joints: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper limits (k,) [rad] of ``joints``."""
        return (
            np.array([self.joint_limits[j][0] for j in joints]),
            np.array([self.joint_limits[j][1] for j in joints]),
        )

    def set_joints(self, positions: Mapping[str, float]) -> None:
        """Set joint angles [rad] by name and update the kinematics."""
        for name, value in positions.items():
            self.data.qpos[self.model.jnt_qposadr[self.model.joint(name).id]] = value
        mujoco.mj_kinematics(self.model, self.data)

    def chest_to_world(self, p_chest: np.ndarray) -> np.ndarray:
        """World point(s) (3,) or (n, 3) [m] of chest-frame point(s) [m]."""
        return np.asarray(p_chest, float) + self._chest_origin_world

    def world_to_chest(self, p_world: np.ndarray) -> np.ndarray:
        """Chest-frame point(s) (3,) or (n, 3) [m] of world point(s) [m]."""
        return np.asarray(p_world, float) - self._chest_origin_world

    def site_position_chest(self, site: str = WRIST_SITE) -> np.ndarray:
        """Position (3,) [m] of ``site`` in the chest frame at the current joint angles."""
        return self.world_to_chest(self.data.site(site).xpos.copy())

    def eyes_frame_chest(self) -> tuple[np.ndarray, np.ndarray]:
        """Origin (3,) [m] and rotation (3, 3) (columns: the frame's x left, y up, z forward in the
        chest frame) of the eyes' frame, as set (set the eye joints to zero for the frame before them)."""
        body = self.data.body(EYES_BODY)
        return self.world_to_chest(body.xpos.copy()), body.xmat.reshape(3, 3).copy()
