"""Template-to-scene registration: FPFH matches, RANSAC, then ICP (seed 001's SAC-IA + ICP).

``ForearmRegistration(config).fit(template)`` prepares the template (downsampled, its normals
and FPFH features); ``register(scene_points, depth, intrinsics)`` finds the forearm in a cropped
cloud without an initial guess, ``refine(scene_points, initial, depth, intrinsics)`` tracks it
from a previous pose with ICP alone. Both return a :class:`Registration` (accepted or not, with
the reason) so the caller decides what to report. Open3D's RANSAC on feature correspondences
(Rusu et al. 2009's SAC-IA is its ancestor: sample 3 points, match by FPFH, keep the transform
with most inliers, with edge-length and distance pre-checks) replaces PCL's SAC-IA; ICP is
point-to-plane, coarse then fine. Open3D's random generator is seeded before every RANSAC, so
a frame gives the same pose every time it is processed on the same number of threads.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from services.sim.camera import Intrinsics
from services.vision.forearm.cloud_features import FeatureConfig, fpfh, scene_cloud, template_cloud
from services.vision.forearm.pose_quality import Visibility, pose_covariance, visible_fitness
from services.vision.forearm.template import ForearmTemplate
from services.vision.open3d_loader import o3d

REG = o3d.pipelines.registration


@dataclass(frozen=True)
class RegistrationConfig:
    """Parameters of the registration (lengths [m]).

    ``ransac_distance_m``: inlier distance of a RANSAC hypothesis; ``ransac_iterations`` and
    ``ransac_confidence``: its stopping rule; ``ransac_attempts``: the most RANSAC runs (seeds
    ``seed``, ``seed + 1``, ...; the first accepted pose ends the search). Each run's pose, turned about
    the template's long axis in ``symmetry_rolls`` steps and end to end
    (:func:`symmetry_candidates`: the forearm is nearly a cylinder, so a rolled or flipped fit
    explains most points too), is refined by a coarse ICP stage, and the candidate
    whose visible template agrees best with the depth image goes on to the fine stages and the
    acceptance checks. ``icp_distances_m``: the correspondence distances
    of successive ICP stages; ``icp_iterations`` per stage. Acceptance: at least
    ``min_scene_points`` after downsampling, ``min_visible_points`` template points usable in the
    depth image, a visible fitness ≥ ``min_fitness`` and an ICP inlier RMSE ≤ ``max_rmse_m``.
    The fitness counts depth agreement within ``max(visibility_floor_m, visibility_sigmas ·
    depth_sigma_per_m2 · z²)`` at the forearm's range ``z`` [m]: the structured-light sensor's
    depth noise grows with ``z²`` (``k·σ_d`` = 2.85e-3 · 0.6 /m, ``services/camera/noise_config.py``),
    and a tolerance fixed for 1.5 m would let a forearm laid on the upper arm's cylinder pass at
    0.8 m. ``rmse_scale_m`` shapes
    the confidence; ``rmse_floor_m`` bounds the covariance's σ from below.
    """

    features: FeatureConfig = field(default_factory=FeatureConfig)
    ransac_distance_m: float = 0.01
    ransac_iterations: int = 40_000
    ransac_confidence: float = 0.999
    ransac_attempts: int = 3
    symmetry_rolls: int = 6
    icp_distances_m: tuple[float, ...] = (0.02, 0.01, 0.006)
    icp_iterations: int = 30
    min_scene_points: int = 150
    min_visible_points: int = 60
    min_fitness: float = 0.85
    visibility_floor_m: float = 0.004
    visibility_sigmas: float = 3.0
    depth_sigma_per_m2: float = 0.0017
    max_rmse_m: float = 0.006
    rmse_scale_m: float = 0.004
    rmse_floor_m: float = 0.002
    points_per_patch: float = 16.0
    misregistration_px: float = 0.8
    rotation_floor_rad: float = 0.005
    seed: int = 0


@dataclass(frozen=True)
class Registration:
    """One attempt's outcome: ``T_camera_forearm`` (4, 4), the ICP's ``inlier_rmse_m`` [m], the
    ``visibility`` check, ``covariance`` (6, 6) (see :func:`~.pose_quality.pose_covariance`),
    ``accepted`` and, if not, ``reason``."""

    T_camera_forearm: np.ndarray
    inlier_rmse_m: float
    visibility: Visibility
    covariance: np.ndarray
    accepted: bool
    reason: str | None


def rejected(reason: str) -> Registration:
    """An attempt that produced no pose."""
    return Registration(np.eye(4), float("nan"), Visibility(0.0, 0, np.zeros((0, 2), int)), np.eye(6), False, reason)


def symmetry_candidates(points_m: np.ndarray, rolls: int = 6) -> list[np.ndarray]:
    """Turns (4, 4) of the template's frame that a near-cylinder hides from RANSAC and ICP: ``rolls``
    equal rotations about the principal (long) axis of ``points_m`` (N, 3) through their centroid,
    each also with the end-to-end half turn about the second axis. The first is the identity."""
    centroid = points_m.mean(axis=0)
    _, _, axes = np.linalg.svd(points_m - centroid, full_matrices=False)
    end_to_end = 2.0 * np.outer(axes[1], axes[1]) - np.eye(3)  # rotation by π about the second axis
    out = []
    for flip in (np.eye(3), end_to_end):
        for k in range(rolls):
            turn = Rotation.from_rotvec(axes[0] * (2.0 * np.pi * k / rolls)).as_matrix() @ flip
            transform = np.eye(4)
            transform[:3, :3] = turn
            transform[:3, 3] = centroid - turn @ centroid
            out.append(transform)
    return out


class ForearmRegistration:
    """Registers the forearm template on a cropped scene cloud (estimator convention: ``fit``
    stores the prepared template in ``template_cloud_`` and ``template_features_``)."""

    def __init__(self, config: RegistrationConfig | None = None) -> None:
        self.config = config or RegistrationConfig()

    def fit(self, template: ForearmTemplate) -> ForearmRegistration:
        features = self.config.features
        self.template_cloud_ = template_cloud(template.points_m, template.normals, features)
        self.template_features_ = fpfh(self.template_cloud_, features)
        self.template_points_ = np.asarray(self.template_cloud_.points)
        self.template_normals_ = np.asarray(self.template_cloud_.normals)
        self.candidates_ = symmetry_candidates(self.template_points_, self.config.symmetry_rolls)
        return self

    def register(self, scene_points_m: np.ndarray, depth: np.ndarray, intrinsics: Intrinsics) -> Registration:
        """Find the forearm in ``scene_points_m`` (N, 3) [m, optical frame] with no initial guess;
        ``depth`` (H, W) [m] and ``intrinsics`` are the frame's (for the visibility check)."""
        cfg = self.config
        scene = self._scene(scene_points_m)
        if isinstance(scene, str):
            return rejected(scene)
        scene_features = fpfh(scene, cfg.features)
        finals: list[tuple[float, Registration]] = []
        for attempt in range(cfg.ransac_attempts):
            o3d.utility.random.seed(cfg.seed + attempt)
            coarse = REG.registration_ransac_based_on_feature_matching(
                self.template_cloud_,
                scene,
                self.template_features_,
                scene_features,
                False,
                cfg.ransac_distance_m,
                REG.TransformationEstimationPointToPoint(False),
                3,
                [
                    REG.CorrespondenceCheckerBasedOnEdgeLength(0.9),
                    REG.CorrespondenceCheckerBasedOnDistance(cfg.ransac_distance_m),
                ],
                REG.RANSACConvergenceCriteria(cfg.ransac_iterations, cfg.ransac_confidence),
            )
            if len(coarse.correspondence_set) < 3:
                continue
            candidates = []
            for flip in self.candidates_:
                coarse_pose = self._align(scene, np.asarray(coarse.transformation) @ flip, cfg.icp_distances_m[:1])
                candidates.append((self._ranking(coarse_pose, depth, intrinsics), coarse_pose))
            best = max(candidates, key=lambda pair: pair[0])[1]
            final = self._icp(scene, best, depth, intrinsics, cfg.icp_distances_m[1:])
            if final.accepted:
                return final
            finals.append((self._ranking(final.T_camera_forearm, depth, intrinsics), final))
        if not finals:
            return rejected(f"RANSAC found no consistent feature matches in {cfg.ransac_attempts} attempts")
        return max(finals, key=lambda pair: pair[0])[1]

    def tolerance_m(self, range_m: float) -> float:
        """The depth agreement tolerance [m] of the visibility check at ``range_m`` [m]."""
        cfg = self.config
        return max(cfg.visibility_floor_m, cfg.visibility_sigmas * cfg.depth_sigma_per_m2 * range_m**2)

    def _ranking(self, T_camera_forearm: np.ndarray, depth: np.ndarray, intrinsics: Intrinsics) -> float:
        """The visible fitness (scaled down when fewer than ``min_visible_points`` are usable)."""
        fine = visible_fitness(
            T_camera_forearm,
            self.template_points_,
            self.template_normals_,
            depth,
            intrinsics,
            self.tolerance_m(float(T_camera_forearm[2, 3])),
        )
        usable = min(fine.usable, self.config.min_visible_points) / self.config.min_visible_points
        return fine.fitness * usable

    def refine(
        self, scene_points_m: np.ndarray, initial: np.ndarray, depth: np.ndarray, intrinsics: Intrinsics
    ) -> Registration:
        """ICP alone from ``initial`` ``T_camera_forearm`` (4, 4) (tracking from the last pose)."""
        scene = self._scene(scene_points_m)
        if isinstance(scene, str):
            return rejected(scene)
        return self._icp(scene, initial, depth, intrinsics, self.config.icp_distances_m)

    def _scene(self, points_m: np.ndarray) -> Any:
        if len(points_m) < self.config.min_scene_points:
            return f"crop holds {len(points_m)} points, fewer than {self.config.min_scene_points}"
        scene = scene_cloud(points_m, self.config.features)
        if len(scene.points) < self.config.min_scene_points:
            return (
                f"crop holds {len(scene.points)} points after {self.config.features.voxel_m * 1e3:.0f} mm "
                f"downsampling, fewer than {self.config.min_scene_points}"
            )
        return scene

    def _align(self, scene: Any, initial: np.ndarray, distances_m: tuple[float, ...]) -> np.ndarray:
        """Point-to-plane ICP stages from ``initial`` (4, 4), one per correspondence distance [m]."""
        transform = np.asarray(initial, np.float64)
        for distance in distances_m:
            result = REG.registration_icp(
                self.template_cloud_,
                scene,
                distance,
                transform,
                REG.TransformationEstimationPointToPlane(),
                REG.ICPConvergenceCriteria(max_iteration=self.config.icp_iterations),
            )
            transform = np.asarray(result.transformation)
        return transform

    def _icp(
        self, scene: Any, initial: np.ndarray, depth: np.ndarray, intrinsics: Intrinsics, distances_m: tuple[float, ...]
    ) -> Registration:
        """ICP stages from ``initial``, then the acceptance checks, confidence inputs and covariance."""
        cfg = self.config
        transform = self._align(scene, initial, distances_m)
        result = REG.evaluate_registration(self.template_cloud_, scene, cfg.icp_distances_m[-1], transform)
        rmse = float(result.inlier_rmse) if len(result.correspondence_set) else float("inf")
        visibility = visible_fitness(
            transform,
            self.template_points_,
            self.template_normals_,
            depth,
            intrinsics,
            self.tolerance_m(float(transform[2, 3])),
        )
        information = REG.get_information_matrix_from_point_clouds(
            self.template_cloud_, scene, cfg.icp_distances_m[-1], transform
        )
        covariance = pose_covariance(
            np.asarray(information),
            transform[:3, 3],
            rmse,
            cfg.rmse_floor_m,
            cfg.points_per_patch,
            cfg.misregistration_px * float(transform[2, 3]) / intrinsics.fx,
            cfg.rotation_floor_rad,
        )
        reason = None
        if visibility.usable < cfg.min_visible_points:
            reason = f"only {visibility.usable} template points visible, fewer than {cfg.min_visible_points}"
        elif visibility.fitness < cfg.min_fitness:
            reason = f"visible fitness {visibility.fitness:.2f} below {cfg.min_fitness:.2f}"
        elif not rmse <= cfg.max_rmse_m:
            reason = f"ICP inlier RMSE {rmse * 1e3:.1f} mm above {cfg.max_rmse_m * 1e3:.1f} mm"
        return Registration(transform, rmse, visibility, covariance, reason is None, reason)

    def confidence(self, registration: Registration) -> float:
        """``fitness · exp(−rmse²/(2·rmse_scale²))`` in [0, 1] (0 if not accepted)."""
        if not registration.accepted:
            return 0.0
        scale = self.config.rmse_scale_m
        return float(registration.visibility.fitness * np.exp(-0.5 * (registration.inlier_rmse_m / scale) ** 2))
