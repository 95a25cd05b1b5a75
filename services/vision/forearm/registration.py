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
    ``ransac_confidence``: its stopping rule; ``ransac_attempts``: RANSAC runs (seeds ``seed``,
    ``seed + 1``, ...). Each run's pose and its three 180° turns about the template's principal
    axes (the forearm is nearly a cylinder: a flipped fit explains most points too) are refined
    by ICP, and the candidate whose visible template agrees best with the depth image within
    ``ranking_tolerance_m`` wins. ``icp_distances_m``: the correspondence distances
    of successive ICP stages; ``icp_iterations`` per stage. Acceptance: at least
    ``min_scene_points`` after downsampling, ``min_visible_points`` template points usable in the
    depth image, a visible fitness ≥ ``min_fitness`` (depth agreement within
    ``visibility_tolerance_m``) and an ICP inlier RMSE ≤ ``max_rmse_m``. ``rmse_scale_m`` shapes
    the confidence; ``rmse_floor_m`` bounds the covariance's σ from below.
    """

    features: FeatureConfig = field(default_factory=FeatureConfig)
    ransac_distance_m: float = 0.01
    ransac_iterations: int = 40_000
    ransac_confidence: float = 0.999
    ransac_attempts: int = 2
    icp_distances_m: tuple[float, ...] = (0.02, 0.01, 0.006)
    icp_iterations: int = 30
    min_scene_points: int = 150
    min_visible_points: int = 60
    min_fitness: float = 0.85
    visibility_tolerance_m: float = 0.012
    ranking_tolerance_m: float = 0.005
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


def principal_flips(points_m: np.ndarray) -> list[np.ndarray]:
    """The identity and the 180° turns (4, 4) about the principal axes of ``points_m`` (N, 3)
    through their centroid, as transforms of the template's frame."""
    centroid = points_m.mean(axis=0)
    _, _, axes = np.linalg.svd(points_m - centroid, full_matrices=False)
    flips = [np.eye(4)]
    for axis in axes:
        turn = 2.0 * np.outer(axis, axis) - np.eye(3)  # rotation by π about the axis
        flip = np.eye(4)
        flip[:3, :3] = turn
        flip[:3, 3] = centroid - turn @ centroid
        flips.append(flip)
    return flips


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
        self.flips_ = principal_flips(self.template_points_)
        return self

    def register(self, scene_points_m: np.ndarray, depth: np.ndarray, intrinsics: Intrinsics) -> Registration:
        """Find the forearm in ``scene_points_m`` (N, 3) [m, optical frame] with no initial guess;
        ``depth`` (H, W) [m] and ``intrinsics`` are the frame's (for the visibility check)."""
        cfg = self.config
        scene = self._scene(scene_points_m)
        if isinstance(scene, str):
            return rejected(scene)
        scene_features = fpfh(scene, cfg.features)
        candidates: list[tuple[float, np.ndarray]] = []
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
            for flip in self.flips_:
                coarse_pose = self._align(scene, np.asarray(coarse.transformation) @ flip, cfg.icp_distances_m[:1])
                candidates.append((self._ranking(coarse_pose, depth, intrinsics), coarse_pose))
        if not candidates:
            return rejected(f"RANSAC found no consistent feature matches in {cfg.ransac_attempts} attempts")
        best = max(candidates, key=lambda pair: pair[0])[1]
        return self._icp(scene, best, depth, intrinsics, cfg.icp_distances_m[1:])

    def _ranking(self, T_camera_forearm: np.ndarray, depth: np.ndarray, intrinsics: Intrinsics) -> float:
        """Agreement within ``ranking_tolerance_m`` of the visible template (scaled down when fewer
        than ``min_visible_points`` are usable)."""
        fine = visible_fitness(
            T_camera_forearm,
            self.template_points_,
            self.template_normals_,
            depth,
            intrinsics,
            self.config.ranking_tolerance_m,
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
            transform, self.template_points_, self.template_normals_, depth, intrinsics, cfg.visibility_tolerance_m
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
