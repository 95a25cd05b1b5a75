"""Frame-to-keyframe RGB-D odometry: Open3D's tensor multi-scale ICP on the depth images.

``open3d.t.pipelines.odometry.rgbd_odometry_multi_scale`` with the point-to-plane loss
(projective data association on the depth image pyramid). On this scene's renders, started from
the odometry's prediction, it converged to 0.1-1.2 mm and < 0.01° for motions of up to 10 cm and
11°; the hybrid (photometric + geometric) loss on the colour images settled 3 cm off, so it is
not used. The images are downsampled by ``downsample`` first (nearest pixel for depth, so no
reading is never blended with a surface): at 640x480 a full-resolution run costs ~140 ms.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.sim.camera import Intrinsics
from services.vision.open3d_loader import import_open3d


@dataclass(frozen=True)
class OdometryResult:
    """``current_from_keyframe`` (4, 4): the keyframe's optical frame in the current one
    (maps keyframe points into the current frame); ``fitness``: fraction of the keyframe's
    pixels with a correspondence; ``inlier_rmse_m``: point-to-plane residual [m]."""

    current_from_keyframe: np.ndarray
    fitness: float
    inlier_rmse_m: float


@dataclass(frozen=True)
class DepthFrame:
    """A frame prepared for odometry: depth (h, w) float32 [m] (0: no reading) at the working
    resolution, and the intrinsics scaled to it."""

    depth: np.ndarray
    intrinsics: Intrinsics


class RgbdOdometry:
    """Registers a frame against a keyframe, from an initial guess (the prediction)."""

    def __init__(
        self,
        downsample: int = 2,
        depth_max_m: float = 4.5,
        iterations: tuple[int, ...] = (10, 5, 3),
        depth_outlier_trunc_m: float = 0.07,
    ) -> None:
        if downsample < 1:
            raise ValueError(f"downsample must be a positive integer, got {downsample}")
        if not iterations or min(iterations) < 1:
            raise ValueError(f"iterations must be positive counts, coarse to fine scales last, got {iterations}")
        self.downsample = downsample
        self.depth_max_m = depth_max_m
        self.iterations = iterations
        self.depth_outlier_trunc_m = depth_outlier_trunc_m
        self._o3d = import_open3d()

    def prepare(self, depth: np.ndarray, intrinsics: Intrinsics) -> DepthFrame:
        """``depth`` (H, W) [m] (0 or NaN: no reading) at the working resolution."""
        step = self.downsample
        small = np.nan_to_num(np.asarray(depth, np.float32)[::step, ::step], nan=0.0)
        k = Intrinsics(
            width=small.shape[1],
            height=small.shape[0],
            fx=intrinsics.fx / step,
            fy=intrinsics.fy / step,
            cx=(intrinsics.cx + 0.5) / step - 0.5,
            cy=(intrinsics.cy + 0.5) / step - 0.5,
        )
        return DepthFrame(np.ascontiguousarray(small), k)

    def register(
        self, keyframe: DepthFrame, current: DepthFrame, current_from_keyframe_guess: np.ndarray
    ) -> OdometryResult:
        """The keyframe's pose in the current frame, refined from the guess (4, 4)."""
        o3d = self._o3d
        odometry = o3d.t.pipelines.odometry
        k = o3d.core.Tensor(keyframe.intrinsics.matrix(), o3d.core.Dtype.Float64)

        def image(frame: DepthFrame) -> object:
            blank = np.zeros((*frame.depth.shape, 3), np.float32)  # the point-to-plane loss ignores colour
            return o3d.t.geometry.RGBDImage(o3d.t.geometry.Image(blank), o3d.t.geometry.Image(frame.depth))

        criteria = [odometry.OdometryConvergenceCriteria(n) for n in self.iterations]
        result = odometry.rgbd_odometry_multi_scale(
            image(keyframe),
            image(current),
            k,
            o3d.core.Tensor(np.asarray(current_from_keyframe_guess, np.float64)),
            1.0,
            self.depth_max_m,
            criteria,
            odometry.Method.PointToPlane,
            odometry.OdometryLossParams(self.depth_outlier_trunc_m, 0.05, 0.1),
        )
        return OdometryResult(result.transformation.numpy().copy(), float(result.fitness), float(result.inlier_rmse))
