"""RGB-D SLAM of the head camera: keyframes, visual odometry against them, and the pose filter.

Per frame (:meth:`RgbdSlam.update`):

1. **Predict** the camera's motion since the last frame from the base odometry and the joint
   encoders (``odom_from_camera`` = ``odom → base`` · ``base → head_camera_optical``, both from
   the robot's own sensors).
2. **Register** the frame's depth against the current keyframe's with Open3D's RGB-D odometry
   (:mod:`.rgbd_odometry`), started from that prediction.
3. **Correct** the prediction with the registered pose, unless the registration failed (too few
   correspondences) or disagrees with the prediction beyond the χ² gate: then the prediction
   stands and the frame is flagged ``visual = False``.
   Only one frame in ``register_every`` is registered (the others keep the prediction): the
   registration is most of SLAM's cost, and the odometry carries the pose over one frame.
4. **New keyframe** when the overlap (the share of the keyframe's depth readings that found a
   correspondence) drops below ``keyframe_fitness``, or tracking was lost.

The filter runs *relative to the keyframe* (its covariance starts at zero on each new
keyframe), so the keyframe's own uncertainty is not counted twice; the absolute covariance is
the keyframe's, carried to the current frame, plus the relative one. The map frame is ``odom``
at the first frame (z up, the base's start pose), so map and odometry agree until odometry drifts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.sim.camera import Intrinsics
from services.vision.slam import se3
from services.vision.slam.pose_filter import OdometryNoise, PoseFilter
from services.vision.slam.rgbd_odometry import DepthFrame, RgbdOdometry

CHI2_6DOF_999 = 22.46
"""99.9 % quantile of χ² with 6 degrees of freedom (the gate on a visual correction)."""


@dataclass(frozen=True)
class SlamConfig:
    downsample: int = 2
    """Image pyramid base: 640x480 frames are registered at 320x240."""
    min_fitness: float = 0.3
    """Below this overlap (share of the keyframe's depth readings matched) the registration is not used."""
    keyframe_fitness: float = 0.45
    """Below this share a new keyframe is taken (after the correction)."""
    visual_translation_sigma_m: float = 0.001
    """σ of a registration's translation at overlap 1 [m] (scaled by 1/overlap)."""
    visual_rotation_sigma_rad: float = 0.0005
    """σ of a registration's rotation at fitness 1 [rad]."""
    min_valid_depth: float = 0.2
    """A frame with less than this share of depth readings is not registered."""
    register_every: int = 2
    """Register one frame in this many; the others keep the prediction (``visual = False``,
    never a new keyframe). On the 1.5 m test path with a corrupted odometry (noise seeds 3 and
    5, millimetre depth) every 2nd frame drifted 0.76 % and 1.04 % against 1.19 % and 1.40 %
    for every frame, at half the CPU (8-10 against 16-17 ms a frame); every 3rd, 0.88 % and
    1.29 % at 5-6 ms. Fewer corrections add less of the registration's own error."""


@dataclass(frozen=True)
class SlamEstimate:
    """The camera's pose after one frame: ``map_from_camera`` (4, 4), its ``covariance`` (6, 6)
    as a left perturbation in ``map`` (``[x, y, z, rx, ry, rz]``, m² and rad²), whether vision
    corrected it (``visual``), the registration's ``fitness``, ``new_keyframe`` and ``keyframes``."""

    stamp_ns: int
    map_from_camera: np.ndarray
    covariance: np.ndarray
    visual: bool
    fitness: float
    new_keyframe: bool
    keyframes: int


@dataclass
class _Keyframe:
    frame: DepthFrame
    map_from_keyframe: np.ndarray
    covariance: np.ndarray
    """Right perturbation (6, 6) in the keyframe's frame."""


class RgbdSlam:
    """The SLAM front end; :meth:`update` once per camera frame, in stamp order."""

    def __init__(self, config: SlamConfig | None = None, noise: OdometryNoise | None = None) -> None:
        self.config = config or SlamConfig()
        if self.config.register_every < 1:
            raise ValueError(f"register_every must be at least 1 (every frame), got {self.config.register_every}")
        self.noise = noise or OdometryNoise()
        self._odometry = RgbdOdometry(downsample=self.config.downsample)
        self._keyframe: _Keyframe | None = None
        self._filter: PoseFilter | None = None
        self._last_odom_from_camera: np.ndarray | None = None
        self._last_stamp_ns = -1
        self.keyframes = 0
        self._since_registration = 0

    def update(
        self, stamp_ns: int, depth: np.ndarray, intrinsics: Intrinsics, odom_from_camera: np.ndarray
    ) -> SlamEstimate:
        """One frame: ``depth`` (H, W) float [m] (0: no reading), the camera's intrinsics, and
        ``odom_from_camera`` (4, 4), the optical frame in ``odom`` from odometry and encoders."""
        if stamp_ns <= self._last_stamp_ns:
            raise ValueError(f"frame at {stamp_ns} ns is not after the previous one at {self._last_stamp_ns} ns")
        if np.shape(odom_from_camera) != (4, 4):
            raise ValueError(f"odom_from_camera must be a (4, 4) pose, got shape {np.shape(odom_from_camera)}")
        self._last_stamp_ns = stamp_ns
        previous, self._last_odom_from_camera = self._last_odom_from_camera, np.asarray(odom_from_camera, float)
        if self._keyframe is None or self._filter is None or previous is None:
            frame = self._odometry.prepare(depth, intrinsics)
            self._start_keyframe(frame, self._last_odom_from_camera, np.diag([1e-8] * 6))
            return self._estimate(stamp_ns, visual=True, fitness=1.0, new_keyframe=True)
        self._filter.predict(se3.inverse(previous) @ self._last_odom_from_camera)
        self._since_registration += 1
        if self._since_registration < self.config.register_every:
            return self._estimate(stamp_ns, visual=False, fitness=0.0, new_keyframe=False)
        self._since_registration = 0
        frame = self._odometry.prepare(depth, intrinsics)
        visual, fitness = False, 0.0
        if np.mean(frame.depth > 0) >= self.config.min_valid_depth:
            visual, fitness = self._correct(frame)
        new_keyframe = not visual or fitness < self.config.keyframe_fitness
        if new_keyframe:
            self._start_keyframe(frame, self._filter.pose, self._absolute_right_covariance())
        return self._estimate(stamp_ns, visual, fitness, new_keyframe)

    def _correct(self, frame: DepthFrame) -> tuple[bool, float]:
        assert self._keyframe is not None and self._filter is not None
        guess = se3.inverse(self._filter.pose) @ self._keyframe.map_from_keyframe
        result = self._odometry.register(self._keyframe.frame, frame, guess)
        # overlap: the share of the keyframe's depth readings that found a correspondence
        overlap = result.fitness / max(float(np.mean(self._keyframe.frame.depth > 0)), 1e-3)
        if overlap < self.config.min_fitness:
            return False, overlap
        measured = self._keyframe.map_from_keyframe @ se3.inverse(result.current_from_keyframe)
        scale = 1.0 / max(overlap, 1e-3)
        sigma_t = self.config.visual_translation_sigma_m * scale
        sigma_r = self.config.visual_rotation_sigma_rad * scale
        covariance = np.diag([sigma_t**2] * 3 + [sigma_r**2] * 3)
        residual = se3.log(se3.inverse(self._filter.pose) @ measured)
        innovation = self._filter.covariance + covariance
        if float(residual @ np.linalg.solve(innovation, residual)) > CHI2_6DOF_999:
            return False, overlap
        self._filter.correct(measured, covariance)
        return True, overlap

    def _start_keyframe(self, frame: DepthFrame, pose: np.ndarray, covariance: np.ndarray) -> None:
        self._keyframe = _Keyframe(frame, np.array(pose, float), np.array(covariance, float))
        self._filter = PoseFilter(pose, np.zeros((6, 6)), self.noise)
        self.keyframes += 1

    def _absolute_right_covariance(self) -> np.ndarray:
        assert self._keyframe is not None and self._filter is not None
        relative = se3.inverse(self._keyframe.map_from_keyframe) @ self._filter.pose
        carry = se3.adjoint(se3.inverse(relative))
        return carry @ self._keyframe.covariance @ carry.T + self._filter.covariance

    def _estimate(self, stamp_ns: int, visual: bool, fitness: float, new_keyframe: bool) -> SlamEstimate:
        assert self._filter is not None
        pose = self._filter.pose.copy()
        to_map = se3.adjoint(pose)
        covariance = to_map @ self._absolute_right_covariance() @ to_map.T
        return SlamEstimate(
            stamp_ns, pose, 0.5 * (covariance + covariance.T), visual, fitness, new_keyframe, self.keyframes
        )
