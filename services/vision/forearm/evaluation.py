"""The forearm pipeline against the simulator's ground truth, without the bus.

``evaluate_forearm(ForearmEvaluationConfig(...))`` renders seeded head-camera views of the seated
user's forearm (:mod:`.views`) at 0.6-1.5 m, applies the camera noise model, and registers the
template on the crop around the user. The crop is placed as the service would place it: the
robot first turns its head to the HMD marker, the marker pipeline
(:class:`~services.vision.markers.MarkerDetector`) gives its pose, the neck turns back to the
arm, and the marker pose is carried into the new camera frame through the neck's kinematics (the
joint encoders; the base does not move in between). If the marker is not found, the coarse crop
is used (and counted). Then, per sequence, the user's shoulder hinge raises the arm while the
tracker follows it with ICP from frame to frame. Last, seeded views of the room without people
(neither the user nor a partner of the placing set-up, whose arms are the same capsules) are run
through the pipeline as the service runs it (the HMD marker looked for in the frame; a crop only
if it is found) and every detection there is false (``false_detections``); the same views are
also registered on the coarse crop, the acceptance check alone standing between the room's
other cylinders and a detection (``false_detections_coarse_crop``). Errors: position =
distance between the estimated and the true ``user_forearm`` site [mm]; angle = the angle of
``R_estimated^T · R_true`` [deg].
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from services.camera.noise import apply_camera_noise
from services.camera.noise_config import CameraNoiseConfig
from services.vision.forearm.crop import coarse_crop, user_forearm_crop
from services.vision.forearm.detection import ForearmDetection
from services.vision.forearm.point_cloud import OrientedBox, invert_transform
from services.vision.forearm.registration import ForearmRegistration, RegistrationConfig
from services.vision.forearm.template import ForearmTemplate
from services.vision.forearm.template_recording import record_template
from services.vision.forearm.tracker import ForearmTracker
from services.vision.forearm.views import ForearmScene, place_facing_forearm, place_without_people
from services.vision.marker_evaluation import rotation_error_deg
from services.vision.markers import MarkerDetector
from sim.textures import HMD_MARKER_ID

FRAME_PERIOD_NS = 66_666_667
"""Stamps of successive evaluation frames: the camera's 15 Hz [ns]."""


class ForearmEvaluationConfig(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    views: int = Field(default=100, ge=0, description="registrations from single views of the resting arm")
    sequences: int = Field(default=4, ge=0, description="arm-raise sequences tracked with ICP")
    empty_views: int = Field(default=20, ge=0, description="views without people (false detections)")
    seed: int = Field(default=0, ge=0, description="seeds the poses, the noise and RANSAC")
    distance_m: tuple[float, float] = Field(default=(0.6, 1.5), description="camera-forearm distance range [m]")
    bearing_deg: float = Field(default=45.0, ge=0, lt=90, description="view direction off the user's forward, ± [deg]")
    raise_m: tuple[float, float] = Field(default=(0.10, 0.20), description="lift of the mid forearm per sequence [m]")
    raise_frames: int = Field(default=20, ge=2, description="frames (at 15 Hz) over which the arm is raised")
    noise: CameraNoiseConfig = CameraNoiseConfig()


@dataclass(frozen=True)
class PoseError:
    """One frame: true camera-forearm distance [m], errors [mm], [deg] (NaN if not found), whether
    the error lies within the reported covariance's 3σ, and (sequences) the arm's lift [m]."""

    distance_m: float
    error_mm: float
    error_deg: float
    within_3_sigma: bool
    lift_m: float = 0.0


@dataclass(frozen=True)
class ForearmEvaluation:
    views: list[PoseError]
    tracking: list[PoseError]
    false_detections: int
    false_detections_coarse_crop: int
    empty_views: int
    marker_crops: int
    seconds: float

    def summary(self) -> dict[str, Any]:
        """The figures (JSON-ready): ``forearm`` (single-view registration), ``forearm_tracking``
        (frames of the raise sequences), ``false_detections``."""
        out: dict[str, Any] = {"forearm": _errors(self.views), "forearm_tracking": _errors(self.tracking)}
        out["forearm"]["marker_crop_rate"] = round(self.marker_crops / len(self.views), 3) if self.views else None
        if self.tracking:
            lifts = [e.lift_m for e in self.tracking]
            out["forearm_tracking"]["max_lift_m"] = round(float(max(lifts)), 3)
        if self.views:
            distances = [e.distance_m for e in self.views]
            out["distance_m"] = [round(min(distances), 3), round(max(distances), 3)]
        out["false_detections"] = self.false_detections
        out["false_detections_coarse_crop"] = self.false_detections_coarse_crop
        out["empty_views"] = self.empty_views
        return out


def _errors(errors: list[PoseError]) -> dict[str, Any]:
    mm = np.array([e.error_mm for e in errors])
    deg = np.array([e.error_deg for e in errors])
    found = np.isfinite(mm)
    if not found.any():
        return {"frames": len(errors), "detection_rate": 0.0 if errors else None}
    return {
        "median_mm": round(float(np.median(mm[found])), 2),
        "p95_mm": round(float(np.percentile(mm[found], 95)), 2),
        "median_deg": round(float(np.median(deg[found])), 2),
        "p95_deg": round(float(np.percentile(deg[found], 95)), 2),
        "detection_rate": round(float(found.mean()), 3),
        "within_3_sigma_rate": round(float(np.mean([e.within_3_sigma for e in errors if np.isfinite(e.error_mm)])), 3),
        "frames": len(errors),
    }


def pose_error(found: list[ForearmDetection], truth: np.ndarray, lift_m: float = 0.0) -> PoseError:
    """Compare the detections with the true ``T_camera_forearm`` (4, 4)."""
    distance = float(np.linalg.norm(truth[:3, 3]))
    if not found:
        return PoseError(distance, float("nan"), float("nan"), False, lift_m)
    detection = found[0]
    error = detection.position_m - truth[:3, 3]
    mahalanobis_sq = float(error @ np.linalg.solve(detection.covariance[:3, :3], error))
    angle = rotation_error_deg(detection.rotation, truth[:3, :3])
    return PoseError(distance, float(np.linalg.norm(error) * 1e3), angle, mahalanobis_sq <= 14.16, lift_m)
    # 14.16: the 99.7 % quantile of χ² with 3 degrees of freedom ("within 3 σ" in 3-D)


class NoisyFrames:
    """Renders the scene's current state through the noise model, one stamp per frame."""

    def __init__(self, scene: ForearmScene, noise: CameraNoiseConfig) -> None:
        self.scene, self.noise, self.count = scene, noise, 0

    def grab(self) -> tuple[np.ndarray, np.ndarray]:
        rgb, depth = self.scene.camera.render(self.scene.data)
        assert depth is not None
        stamp = self.count * FRAME_PERIOD_NS
        self.count += 1
        return apply_camera_noise(rgb, depth, self.scene.intrinsics.matrix(), stamp, self.noise)


def crop_from_marker(scene: ForearmScene, frames: NoisyFrames, detector: MarkerDetector) -> OrientedBox | None:
    """Look at the HMD marker, localise it, look back at the arm: the crop in the arm view's frame
    (``None`` if the marker was not found)."""
    base, yaw = scene.base()
    neck = scene.neck()
    T_world_arm_view = scene.camera_world()
    w, h = scene.intrinsics.width, scene.intrinsics.height
    scene.aim_at_marker(np.array([w / 2, h / 2]), neck_roll=neck["neck_roll"])
    rgb, depth = frames.grab()
    markers = [m for m in detector.detect(rgb, depth, scene.intrinsics) if m.marker_id == HMD_MARKER_ID]
    T_world_marker_view = scene.camera_world()
    scene.set_pose(base, yaw, neck)
    if not markers:
        return None
    T_arm_view_marker = invert_transform(T_world_arm_view) @ T_world_marker_view @ markers[0].transform()
    return user_forearm_crop(T_arm_view_marker)


def shoulder_for_lift(scene: ForearmScene, lift_m: float) -> float:
    """The shoulder angle [rad] that moves the ``user_forearm`` site by ``lift_m`` [m] (chord length)."""
    scene.set_shoulder(0.0)
    site = scene.model.site("user_forearm").id
    radius = float(np.linalg.norm(scene.model.site_pos[site][[0, 2]]))  # the hinge is about the body's y
    return -2.0 * float(np.arcsin(min(lift_m / (2 * radius), 1.0)))


def evaluate_forearm(
    config: ForearmEvaluationConfig | None = None,
    progress: Callable[[str], None] | None = None,
    template: ForearmTemplate | None = None,
    registration: RegistrationConfig | None = None,
) -> ForearmEvaluation:
    """Run the evaluation (see the module doc); ``progress`` gets a line every 10 views."""
    cfg = config or ForearmEvaluationConfig()
    start = time.perf_counter()
    rng = np.random.default_rng(cfg.seed)
    scene = ForearmScene()
    frames = NoisyFrames(scene, cfg.noise.model_copy(update={"seed": cfg.seed}))
    marker_detector = MarkerDetector()
    views: list[PoseError] = []
    tracking: list[PoseError] = []
    false_detections, false_coarse, marker_crops = 0, 0, 0
    try:
        fitted = ForearmRegistration(registration or RegistrationConfig(seed=cfg.seed)).fit(
            template or record_template(scene)
        )
        tracker = ForearmTracker(fitted)
        for index in range(cfg.views):
            scene.set_shoulder(0.0)
            place_facing_forearm(scene, rng, cfg.distance_m, cfg.bearing_deg)
            crop = crop_from_marker(scene, frames, marker_detector)
            marker_crops += crop is not None
            _, depth = frames.grab()
            tracker.reset()
            found = tracker.update(depth, scene.intrinsics, crop or coarse_crop())
            views.append(pose_error(found, scene.forearm_in_camera()))
            if progress is not None and (index + 1) % 10 == 0:
                progress(f"forearm views {index + 1}/{cfg.views}")
        for index in range(cfg.sequences):
            scene.set_shoulder(0.0)
            place_facing_forearm(scene, rng, (0.8, 1.2), cfg.bearing_deg, target_box=(0.45, 0.6))
            lift = float(rng.uniform(*cfg.raise_m))
            final_angle = shoulder_for_lift(scene, lift)
            crop = crop_from_marker(scene, frames, marker_detector) or coarse_crop()
            tracker.reset()
            rest = scene.forearm_world()[:3, 3]
            for frame in range(cfg.raise_frames + 1):
                scene.set_shoulder(final_angle * frame / cfg.raise_frames)
                _, depth = frames.grab()
                found = tracker.update(depth, scene.intrinsics, crop)
                moved = float(np.linalg.norm(scene.forearm_world()[:3, 3] - rest))
                if frame > 0:
                    tracking.append(pose_error(found, scene.forearm_in_camera(), moved))
            if progress is not None:
                progress(f"forearm raise sequences {index + 1}/{cfg.sequences} (lift {lift * 100:.0f} cm)")
        scene.set_shoulder(0.0)
        for _ in range(cfg.empty_views):
            place_without_people(scene, rng)
            rgb, depth = frames.grab()
            tracker.reset()
            markers = [m for m in marker_detector.detect(rgb, depth, scene.intrinsics) if m.marker_id == HMD_MARKER_ID]
            crop = user_forearm_crop(markers[0].transform()) if markers else None
            false_detections += len(tracker.update(depth, scene.intrinsics, crop))
            tracker.reset()
            false_coarse += len(tracker.update(depth, scene.intrinsics, coarse_crop()))
    finally:
        scene.close()
    seconds = time.perf_counter() - start
    return ForearmEvaluation(views, tracking, false_detections, false_coarse, cfg.empty_views, marker_crops, seconds)
