"""The marker pipeline against the simulator's ground truth, without the bus.

``evaluate_markers(MarkerEvaluationConfig(...))`` renders seeded views of the HMD marker
(:mod:`.marker_views`), applies the camera noise model, runs :class:`~.markers.MarkerDetector`
with depth and, as the baseline, without it (plain IPPE with sub-pixel corners), and compares
each pose with the ``hmd_marker`` site; then it renders seeded views without the marker and
counts any detection there as false. Errors: position = distance between the estimated and the
true marker centre [mm]; angle = the angle of ``R_estimated^T · R_true`` [deg].
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from services.camera.noise import CameraMotion, apply_camera_noise
from services.camera.noise_config import CameraNoiseConfig
from services.vision.marker_pose import MarkerPose
from services.vision.marker_views import MarkerScene, place_facing_marker, place_without_marker
from services.vision.markers import MarkerConfig, MarkerDetector
from sim.textures import HMD_MARKER_ID

FRAME_PERIOD_NS = 66_666_667
"""Stamps of successive evaluation frames: the camera's 15 Hz [ns]."""


class MarkerEvaluationConfig(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    views: int = Field(default=200, ge=1, description="views of the marker")
    empty_views: int = Field(default=50, ge=0, description="views without the marker (false detections)")
    seed: int = Field(default=0, ge=0, description="seeds the poses and (with it) the noise")
    distance_m: tuple[float, float] = Field(default=(0.8, 1.3), description="camera-marker distance range [m]")
    bearing_deg: float = Field(default=30.0, ge=0, lt=80, description="view direction off the marker normal, ± [deg]")
    angular_speed_radps: float = Field(default=0.0, ge=0, description="head turning during the exposure [rad/s]")
    noise: CameraNoiseConfig = CameraNoiseConfig()
    markers: MarkerConfig = MarkerConfig()


@dataclass(frozen=True)
class ViewResult:
    """One view: true distance [m], and per method (``fused``: with depth; ``pnp``: colour only)
    the errors [mm], [deg] (NaN if the marker was not detected)."""

    distance_m: float
    fused_mm: float
    fused_deg: float
    pnp_mm: float
    pnp_deg: float
    depth_refined: bool
    within_3_sigma: bool


@dataclass(frozen=True)
class MarkerEvaluation:
    views: list[ViewResult]
    false_detections: int
    empty_views: int
    seconds: float

    def summary(self) -> dict[str, Any]:
        """The figures (JSON-ready): ``marker`` with depth fusion, ``marker_pnp`` without, and
        ``false_detections``."""
        out: dict[str, Any] = {}
        for key, attr in (("marker", "fused"), ("marker_pnp", "pnp")):
            mm = np.array([getattr(v, f"{attr}_mm") for v in self.views])
            deg = np.array([getattr(v, f"{attr}_deg") for v in self.views])
            found = np.isfinite(mm)
            out[key] = {
                "median_mm": _round(np.median(mm[found])) if found.any() else None,
                "p95_mm": _round(np.percentile(mm[found], 95)) if found.any() else None,
                "median_deg": _round(np.median(deg[found])) if found.any() else None,
                "p95_deg": _round(np.percentile(deg[found], 95)) if found.any() else None,
                "detection_rate": _round(found.mean()),
                "views": len(self.views),
            }
        marker = out["marker"]
        marker["depth_refined_rate"] = _round(np.mean([v.depth_refined for v in self.views]))
        marker["within_3_sigma_rate"] = _round(np.mean([v.within_3_sigma for v in self.views]))
        distances = [v.distance_m for v in self.views]
        out["distance_m"] = [_round(min(distances)), _round(max(distances))]
        out["false_detections"] = self.false_detections
        out["empty_views"] = self.empty_views
        return out


def _round(value: float | np.floating) -> float:
    return round(float(value), 3)


def rotation_error_deg(estimated: np.ndarray, truth: np.ndarray) -> float:
    """Angle [deg] of the rotation between two rotation matrices (3, 3)."""
    cosine = (np.trace(estimated.T @ truth) - 1.0) / 2.0
    return float(np.rad2deg(np.arccos(np.clip(cosine, -1.0, 1.0))))


def _errors(found: list[MarkerPose], rotation: np.ndarray, position: np.ndarray) -> tuple[float, float, bool]:
    matches = [m for m in found if m.marker_id == HMD_MARKER_ID]
    if not matches:
        return float("nan"), float("nan"), False
    marker = matches[0]
    error = marker.position_m - position
    mahalanobis_sq = float(error @ np.linalg.solve(marker.covariance[:3, :3], error))
    return float(np.linalg.norm(error) * 1e3), rotation_error_deg(marker.rotation, rotation), mahalanobis_sq <= 14.16
    # 14.16: the 99.7 % quantile of χ² with 3 degrees of freedom ("within 3 σ" in 3-D)


def _motion(rng: np.random.Generator, speed: float) -> CameraMotion | None:
    if speed <= 0:
        return None
    axis = rng.normal(size=3)
    return CameraMotion(angular_radps=speed * axis / np.linalg.norm(axis))


def evaluate_markers(
    config: MarkerEvaluationConfig | None = None, progress: Callable[[str], None] | None = None
) -> MarkerEvaluation:
    """Run the evaluation (see the module doc); ``progress`` gets a line every 25 views."""
    cfg = config or MarkerEvaluationConfig()
    start = time.perf_counter()
    rng = np.random.default_rng(cfg.seed)
    noise = cfg.noise.model_copy(update={"seed": cfg.seed})
    detector = MarkerDetector(cfg.markers)
    scene = MarkerScene()
    camera_matrix = scene.intrinsics.matrix()
    results = []
    false_detections = 0
    try:
        for index in range(cfg.views):
            place_facing_marker(scene, rng, cfg.distance_m, cfg.bearing_deg)
            view = scene.render()
            rgb, depth = apply_camera_noise(
                view.rgb,
                view.depth,
                camera_matrix,
                index * FRAME_PERIOD_NS,
                noise,
                _motion(rng, cfg.angular_speed_radps),
            )
            fused = detector.detect(rgb, depth, scene.intrinsics)
            pnp = detector.detect(rgb, None, scene.intrinsics)
            fused_mm, fused_deg, within = _errors(fused, view.marker_rotation, view.marker_position_m)
            pnp_mm, pnp_deg, _ = _errors(pnp, view.marker_rotation, view.marker_position_m)
            refined = bool(fused and fused[0].depth_refined)
            distance = float(np.linalg.norm(view.marker_position_m))
            results.append(ViewResult(distance, fused_mm, fused_deg, pnp_mm, pnp_deg, refined, within))
            if progress is not None and (index + 1) % 25 == 0:
                progress(f"marker views {index + 1}/{cfg.views}")
        for index in range(cfg.empty_views):
            place_without_marker(scene, rng)
            view = scene.render()
            stamp = (cfg.views + index) * FRAME_PERIOD_NS
            rgb, depth = apply_camera_noise(view.rgb, view.depth, camera_matrix, stamp, noise)
            false_detections += len(detector.detect(rgb, depth, scene.intrinsics))
    finally:
        scene.close()
    return MarkerEvaluation(results, false_detections, cfg.empty_views, time.perf_counter() - start)
