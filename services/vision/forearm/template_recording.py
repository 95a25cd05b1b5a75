"""Record the forearm template once, from the simulator.

The seated user's arm is rendered with :class:`~services.sim.camera.HeadCamera` from a few known
viewpoints in front of the user (noise-free renders: a template is recorded once, carefully),
each depth image is back-projected, the points on the arm are kept (the forearm capsule, the
hand, and the elbow end of the upper arm: the *forearm region*; a pixel belongs to it if
MuJoCo's segmentation render shows one of the ``user_right_arm`` body's geoms there, so the
armrest under the forearm stays out) and expressed in the forearm's own frame (the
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
    left) of each render; ``surface_tolerance_m`` [m]: how far from its geom's surface an arm pixel's
    point may lie (the render is tessellated); ``upper_arm_m`` [m]: how much of the upper arm, from the elbow, belongs to the region
    (0: forearm and hand only); ``voxel_m`` [m]: the merged cloud's grid."""

    viewpoints: tuple[tuple[float, float], ...] = ((1.0, -50.0), (1.0, -20.0), (1.0, 10.0), (0.8, -35.0))
    surface_tolerance_m: float = 0.006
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


def arm_region(
    points_world: np.ndarray, geom_ids: np.ndarray, scene: ForearmScene, config: TemplateRecordingConfig
) -> np.ndarray:
    """Which world points (N, 3) belong to the forearm region, (N,) bool; ``geom_ids`` (N,): the geom
    the segmentation render shows at each point's pixel (−1: none)."""
    model, data = scene.model, scene.data
    arm = model.body(ARM_BODY).id
    geoms = {model.geom(g).name: g for g in range(model.ngeom) if model.geom_bodyid[g] == arm}
    forearm, hand, upper = geoms["user_r_forearm"], geoms["user_r_hand"], geoms["user_r_upper_arm"]
    keep = (geom_ids == forearm) | (geom_ids == hand)
    if config.upper_arm_m > 0:
        axis = data.geom_xmat[forearm].reshape(3, 3)[:, 2] * model.geom_size[forearm][1]
        ends = data.geom_xpos[forearm] + np.array([axis, -axis])
        elbow = ends[np.argmin(np.linalg.norm(ends - data.geom_xpos[upper], axis=1))]
        keep |= (geom_ids == upper) & (np.linalg.norm(points_world - elbow, axis=1) <= config.upper_arm_m)
    # the render's tessellation and depth precision: drop the odd pixel far from the true surface
    near = np.ones(len(points_world), bool)
    for geom in (forearm, hand, upper):
        on_geom = keep & (geom_ids == geom)
        near[on_geom] = np.abs(distance_to_geom(points_world[on_geom], model, data, geom)) <= config.surface_tolerance_m
    return keep & near


def segmentation_geoms(renderer: mujoco.Renderer, scene: ForearmScene) -> np.ndarray:
    """The geom id (H, W) int shown at each pixel of the head camera (−1: none, or not a geom)."""
    renderer.update_scene(scene.data, camera=scene.camera.camera)
    segmentation = renderer.render()
    ids = segmentation[:, :, 0].astype(int)
    ids[segmentation[:, :, 1] != int(mujoco.mjtObj.mjOBJ_GEOM)] = -1
    return ids


def record_template(scene: ForearmScene, config: TemplateRecordingConfig | None = None) -> ForearmTemplate:
    """Render the user's arm (at rest, shoulder 0) from ``config.viewpoints`` and build the template."""
    cfg = config or TemplateRecordingConfig()
    scene.set_shoulder(0.0)
    centre_px = np.array([scene.intrinsics.cx, scene.intrinsics.cy])
    clouds = []
    counts = []
    renderer = mujoco.Renderer(scene.model, scene.intrinsics.height, scene.intrinsics.width)
    renderer.enable_segmentation_rendering()
    try:
        views = []
        for distance, bearing in cfg.viewpoints:
            view_forearm_from(scene, distance, float(np.deg2rad(bearing)), centre_px)
            _, depth = scene.camera.render(scene.data)
            assert depth is not None
            views.append((depth, segmentation_geoms(renderer, scene), scene.camera_world()))
    finally:
        renderer.close()
    for depth, geoms, T_world_camera in views:
        points_camera, pixels = back_project(depth, scene.intrinsics)
        points_world = transform_points(T_world_camera, points_camera)
        keep = arm_region(points_world, geoms[pixels[:, 1], pixels[:, 0]], scene, cfg)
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
