"""Record the forearm template once, from the simulator.

The seated user's arm is rendered with :class:`~services.sim.camera.HeadCamera` from a few known
viewpoints in front of the user (noise-free renders: a template is recorded once, carefully),
each depth image is back-projected, the points that lie on the arm's surface are kept (the
forearm capsule, the hand, and the elbow end of the upper arm: the *forearm region*, from the
scene's geoms of the ``user_right_arm`` body) and expressed in the forearm's own frame (the
``user_forearm`` site, :mod:`.template`), with normals turned towards the camera that saw them.
The views are merged and downsampled. The elbow end gives the axially symmetric forearm an end
the registration can tell from the wrist; the scene's arm is rigid from shoulder to hand, as a
real user's arm would not be (see ``docs/vision_forearm.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from services.vision.forearm.cloud_features import FeatureConfig, as_cloud, estimate_normals
from services.vision.forearm.point_cloud import back_project, invert_transform, transform_points
from services.vision.forearm.template import ForearmTemplate
from services.vision.forearm.views import ARM_BODY, ForearmScene, view_forearm_from

CAPSULE = mujoco.mjtGeom.mjGEOM_CAPSULE
ELLIPSOID = mujoco.mjtGeom.mjGEOM_ELLIPSOID


@dataclass(frozen=True)
class TemplateRecordingConfig:
    """``viewpoints``: (distance [m], bearing [deg] off the user's forward, positive to the user's
    left) of each render; ``surface_tolerance_m`` [m]: how far from an arm geom's surface a point
    may lie; ``upper_arm_m`` [m]: how much of the upper arm, from the elbow, belongs to the region
    (0: forearm and hand only); ``voxel_m`` [m]: the merged cloud's grid."""

    viewpoints: tuple[tuple[float, float], ...] = ((1.0, -50.0), (1.0, -20.0), (1.0, 10.0), (0.8, -35.0))
    surface_tolerance_m: float = 0.004
    upper_arm_m: float = 0.10
    voxel_m: float = 0.003


def distance_to_geom(points_world: np.ndarray, model: mujoco.MjModel, data: mujoco.MjData, geom: int) -> np.ndarray:
    """Distance (N,) [m] of world points (N, 3) to the surface of a capsule or (approximately) an
    ellipsoid geom (positive outside)."""
    rotation, centre = data.geom_xmat[geom].reshape(3, 3), data.geom_xpos[geom]
    local = (points_world - centre) @ rotation
    size = model.geom_size[geom]
    if model.geom_type[geom] == CAPSULE:
        along = np.clip(local[:, 2], -size[1], size[1])
        return np.linalg.norm(local - np.outer(along, [0.0, 0.0, 1.0]), axis=1) - size[0]
    if model.geom_type[geom] == ELLIPSOID:
        return (np.linalg.norm(local / size, axis=1) - 1.0) * float(np.min(size))
    raise ValueError(f"geom {model.geom(geom).name!r} is neither a capsule nor an ellipsoid")


def arm_region(points_world: np.ndarray, scene: ForearmScene, config: TemplateRecordingConfig) -> np.ndarray:
    """Which world points (N, 3) lie on the forearm region's surface, (N,) bool."""
    model, data = scene.model, scene.data
    arm = model.body(ARM_BODY).id
    geoms = {model.geom(g).name: g for g in range(model.ngeom) if model.geom_bodyid[g] == arm}
    forearm, hand, upper = geoms["user_r_forearm"], geoms["user_r_hand"], geoms["user_r_upper_arm"]
    tolerance = config.surface_tolerance_m
    keep = np.abs(distance_to_geom(points_world, model, data, forearm)) <= tolerance
    keep |= np.abs(distance_to_geom(points_world, model, data, hand)) <= tolerance
    if config.upper_arm_m > 0:
        axis = data.geom_xmat[forearm].reshape(3, 3)[:, 2] * model.geom_size[forearm][1]
        ends = data.geom_xpos[forearm] + np.array([axis, -axis])
        elbow = ends[np.argmin(np.linalg.norm(ends - data.geom_xpos[upper], axis=1))]
        near_elbow = np.linalg.norm(points_world - elbow, axis=1) <= config.upper_arm_m
        keep |= near_elbow & (np.abs(distance_to_geom(points_world, model, data, upper)) <= tolerance)
    return keep


def record_template(scene: ForearmScene, config: TemplateRecordingConfig | None = None) -> ForearmTemplate:
    """Render the user's arm (at rest, shoulder 0) from ``config.viewpoints`` and build the template."""
    cfg = config or TemplateRecordingConfig()
    scene.set_shoulder(0.0)
    centre_px = np.array([scene.intrinsics.cx, scene.intrinsics.cy])
    clouds = []
    counts = []
    for distance, bearing in cfg.viewpoints:
        view_forearm_from(scene, distance, float(np.deg2rad(bearing)), centre_px)
        _, depth = scene.camera.render(scene.data)
        assert depth is not None
        points_camera, _ = back_project(depth, scene.intrinsics)
        T_world_camera = scene.camera_world()
        points_world = transform_points(T_world_camera, points_camera)
        keep = arm_region(points_world, scene, cfg)
        T_forearm_camera = invert_transform(scene.forearm_world()) @ T_world_camera
        points = transform_points(T_forearm_camera, points_camera[keep])
        cloud = estimate_normals(
            as_cloud(points), FeatureConfig(normal_radius_m=0.012), viewpoint_m=T_forearm_camera[:3, 3]
        )
        clouds.append(cloud)
        counts.append(int(keep.sum()))
    merged = clouds[0]
    for cloud in clouds[1:]:
        merged += cloud
    merged = merged.voxel_down_sample(cfg.voxel_m)
    merged.normalize_normals()
    metadata = {
        "source": "sim: user_right_arm of sim.people, HeadCamera 640x480, noise-free",
        "frame": "user_forearm site",
        "viewpoints": [list(v) for v in cfg.viewpoints],
        "points_per_view": counts,
        "surface_tolerance_m": cfg.surface_tolerance_m,
        "upper_arm_m": cfg.upper_arm_m,
        "voxel_m": cfg.voxel_m,
    }
    return ForearmTemplate(np.asarray(merged.points), np.asarray(merged.normals), metadata)
