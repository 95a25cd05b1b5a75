"""The camera's pose in the map: predicted from odometry and encoders, corrected by visual odometry.

An error-state Kalman filter on SE(3): the state is ``T_map_camera`` (4, 4) with a covariance
(6, 6) of a *right* perturbation ``[rho [m], phi [rad]]`` in the camera's optical frame.

- **Predict** with the camera's motion ``delta`` (4, 4) since the last frame, in the previous
  camera frame, as the base odometry (``odom → base``) and the joint encoders (``base →
  head_camera_optical``, ``sim/tf``) give it: ``T ← T · delta``, ``P ← Ad(delta⁻¹) P Ad(delta⁻¹)ᵀ
  + Q``, where ``Q`` grows with the motion as a wheel odometry's error does (the odometry motion
  model of Thrun, Burgard & Fox, *Probabilistic Robotics*, 2005, §5.4: translation noise ∝
  distance, rotation noise ∝ turn and distance), plus a floor for the encoders.
- **Correct** with a measured pose ``T_meas`` and its covariance ``R`` (6, 6, same
  parametrisation): residual ``r = log(T⁻¹ · T_meas)``, gain ``K = P (P + R)⁻¹``,
  ``T ← T · exp(K r)``, ``P ← (I − K) P``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.vision.slam import se3


@dataclass(frozen=True)
class OdometryNoise:
    """How uncertain a motion from the base odometry and encoders is (per frame)."""

    translation_per_m: float = 0.02
    """σ of translation per metre travelled [m/m] (wheel slip, scale)."""
    rotation_per_rad: float = 0.02
    """σ of rotation per radian turned [rad/rad]."""
    rotation_per_m: float = 0.005
    """σ of rotation per metre travelled [rad/m] (heading drift while walking)."""
    translation_floor_m: float = 2e-4
    """σ of translation per frame even at rest [m] (encoder resolution, timing)."""
    rotation_floor_rad: float = 2e-4
    """σ of rotation per frame even at rest [rad]."""

    def covariance(self, delta: np.ndarray) -> np.ndarray:
        """``Q`` (6, 6) of a motion ``delta`` (4, 4)."""
        distance = float(np.linalg.norm(delta[:3, 3]))
        turn = float(np.linalg.norm(se3.log(delta)[3:]))
        sigma_t = self.translation_floor_m + self.translation_per_m * distance
        sigma_r = self.rotation_floor_rad + self.rotation_per_rad * turn + self.rotation_per_m * distance
        return np.diag([sigma_t**2] * 3 + [sigma_r**2] * 3)


class PoseFilter:
    """``T_map_camera`` and its covariance; see the module docstring."""

    def __init__(self, initial_pose: np.ndarray, initial_covariance: np.ndarray, noise: OdometryNoise) -> None:
        if np.shape(initial_pose) != (4, 4) or np.shape(initial_covariance) != (6, 6):
            raise ValueError(
                f"initial pose must be (4, 4) and covariance (6, 6), got {np.shape(initial_pose)} and {np.shape(initial_covariance)}"
            )
        self.pose = np.array(initial_pose, float)
        self.covariance = np.array(initial_covariance, float)
        self.noise = noise

    def predict(self, delta: np.ndarray) -> None:
        """Move by ``delta`` (4, 4): the new camera frame in the previous one."""
        back = se3.adjoint(se3.inverse(delta))
        self.pose = self.pose @ delta
        self.covariance = back @ self.covariance @ back.T + self.noise.covariance(delta)

    def correct(self, measured_pose: np.ndarray, measurement_covariance: np.ndarray) -> np.ndarray:
        """Fuse a measured ``T_map_camera`` (4, 4) with covariance (6, 6); returns the residual (6,)."""
        residual = se3.log(se3.inverse(self.pose) @ measured_pose)
        gain = self.covariance @ np.linalg.inv(self.covariance + measurement_covariance)
        self.pose = self.pose @ se3.exp(gain @ residual)
        self.covariance = (np.eye(6) - gain) @ self.covariance
        self.covariance = 0.5 * (self.covariance + self.covariance.T)
        return residual

    def map_covariance(self) -> np.ndarray:
        """The covariance (6, 6) as a *left* perturbation in the map frame (the wire's convention)."""
        ad = se3.adjoint(self.pose)
        return ad @ self.covariance @ ad.T
