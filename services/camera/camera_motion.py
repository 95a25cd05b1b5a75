"""The head camera's velocity from the simulator's state, for the motion blur of the noise model."""

from __future__ import annotations

import mujoco
import numpy as np

from services.camera.noise import CameraMotion
from services.sim.camera import MUJOCO_TO_OPTICAL
from sim.robot import CAMERA_NAME


def optical_camera_motion(model: mujoco.MjModel, data: mujoco.MjData, camera: str = CAMERA_NAME) -> CameraMotion:
    """The camera's linear [m/s] and angular [rad/s] velocity in its optical frame (z forward,
    x right, y down) from ``data``'s velocities (after ``mj_forward``, or at least
    ``mj_kinematics`` + ``mj_comPos`` + ``mj_comVel``)."""
    velocity = np.zeros(6)  # [angular, linear] in MuJoCo's camera frame (x right, y up, z back)
    mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_CAMERA, model.camera(camera).id, velocity, 1)
    return CameraMotion(linear_mps=MUJOCO_TO_OPTICAL @ velocity[3:], angular_radps=MUJOCO_TO_OPTICAL @ velocity[:3])
