"""Rendered views of the can alone, from seeded viewpoints, with their exact camera poses.

The learned model (:mod:`services.vision.textured.model`) is built from these: a small MuJoCo
scene holds nothing but the can (the same mesh, label texture and lights as the room of
:mod:`sim.world`) on a black background, and one camera moved around it. The can's frame is its
body frame: origin at the can's centre, z along its axis (up), label column 0 at +x.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import mujoco
import numpy as np

from services.sim.camera import Intrinsics, camera_intrinsics, optical_pose
from sim import layout as L
from sim.meshes import add_label_cylinder
from sim.textures import can_label_texture
from sim.world import add_texture_material, look_at_quat

VIEW_CAMERA = "model_view"


@dataclass(frozen=True)
class Viewpoint:
    """Where the camera looks at the can from: ``azimuth_rad`` about the can's z axis (0 on its
    +x axis), ``elevation_rad`` above its equator, ``distance_m`` from its centre [m]; the can is
    turned ``can_yaw_rad`` about the world's vertical first, so that the room's lights fall on
    each side of the label from varied directions, as they do when the can stands anywhere."""

    azimuth_rad: float
    elevation_rad: float
    distance_m: float
    can_yaw_rad: float = 0.0


@dataclass(frozen=True)
class RenderedView:
    """One view: ``rgb`` uint8 (H, W, 3), metric z-depth ``depth`` float32 (H, W) [m] (``inf``
    where nothing was hit), the intrinsics, and the optical camera pose in the can frame:
    ``rotation_can_camera`` (3, 3), ``position_can_camera`` (3,) [m] (OpenCV optical frame)."""

    rgb: np.ndarray
    depth: np.ndarray
    intrinsics: Intrinsics
    rotation_can_camera: np.ndarray
    position_can_camera: np.ndarray


def seeded_viewpoints(
    n_views: int,
    seed: int,
    elevation_deg: tuple[float, float] = (5.0, 55.0),
    distance_m: tuple[float, float] = (0.4, 1.2),
) -> list[Viewpoint]:
    """``n_views`` viewpoints all round the can: azimuths stratified over 360° (one per sector,
    jittered), elevation [deg] and distance [m] drawn uniformly from their ranges."""
    if n_views < 1:
        raise ValueError(f"n_views must be at least 1, got {n_views}")
    rng = np.random.default_rng(seed)
    azimuths = (np.arange(n_views) + rng.random(n_views)) / n_views * 2 * np.pi
    elevations = np.deg2rad(rng.uniform(*elevation_deg, n_views))
    distances = rng.uniform(*distance_m, n_views)
    yaws = rng.uniform(0.0, 2 * np.pi, n_views)
    return [
        Viewpoint(float(a), float(e), float(d), float(y))
        for a, e, d, y in zip(azimuths, elevations, distances, yaws, strict=True)
    ]


def build_can_alone_model(
    label: np.ndarray, width: int, height: int, fovy_deg: float, ambient: float = 0.12
) -> mujoco.MjModel:
    """A scene with only the can (label image ``label``, RGB uint8 (h, w, 3)) and the room's lights."""
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    spec.visual.global_.offwidth = width
    spec.visual.global_.offheight = height
    spec.visual.quality.offsamples = 0
    material = add_texture_material(spec, "can_label", label, specular=0.4)
    add_label_cylinder(spec, "can_mesh", L.CAN_RADIUS, L.CAN_HEIGHT)
    body = spec.worldbody.add_body(name="can", mocap=True)
    body.add_geom(name="can_visual", type=mujoco.mjtGeom.mjGEOM_MESH, meshname="can_mesh", material=material)
    for name, direction in (("sun_a", [0.3, 0.2, -1.0]), ("sun_b", [-0.4, -0.3, -1.0])):
        light = spec.worldbody.add_light(name=name, pos=[0.0, 0.0, 2.0], dir=direction, castshadow=False)
        light.type = mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
        light.diffuse = [0.45, 0.45, 0.43]
        light.ambient = [ambient] * 3
    spec.worldbody.add_camera(name=VIEW_CAMERA, pos=[1.0, 0.0, 0.0], fovy=fovy_deg)
    model = spec.compile()
    model.stat.extent = 2.0  # near/far planes (znear, zfar × extent) fit a can a metre away
    return model


def render_views(
    viewpoints: list[Viewpoint],
    label_seed: int = 0,
    width: int = 640,
    height: int = 480,
    fovy_deg: float = 45.0,
    label: np.ndarray | None = None,
) -> Iterator[RenderedView]:
    """Render the can (label :func:`sim.textures.can_label_texture` of ``label_seed``, or ``label``)
    from each viewpoint, looking at its centre."""
    image = can_label_texture(label_seed) if label is None else label
    model = build_can_alone_model(image, width, height, fovy_deg)
    data = mujoco.MjData(model)
    camera_id = model.camera(VIEW_CAMERA).id
    mocap_id = model.body("can").mocapid[0]
    intrinsics = camera_intrinsics(model, VIEW_CAMERA, width, height)
    with mujoco.Renderer(model, height, width) as renderer:
        for view in viewpoints:
            ce = np.cos(view.elevation_rad)
            azimuth = view.azimuth_rad + view.can_yaw_rad  # in the world
            eye = view.distance_m * np.array([ce * np.cos(azimuth), ce * np.sin(azimuth), np.sin(view.elevation_rad)])
            data.mocap_quat[mocap_id] = [np.cos(view.can_yaw_rad / 2), 0.0, 0.0, np.sin(view.can_yaw_rad / 2)]
            model.cam_pos[camera_id] = eye
            model.cam_quat[camera_id] = look_at_quat(eye, np.zeros(3))
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera=VIEW_CAMERA)
            rgb = renderer.render().copy()
            renderer.enable_depth_rendering()
            renderer.update_scene(data, camera=VIEW_CAMERA)
            depth = renderer.render().copy()
            renderer.disable_depth_rendering()
            far = model.vis.map.zfar * model.stat.extent
            depth[depth >= 0.99 * far] = np.inf
            position, rotation = optical_pose(model, data, VIEW_CAMERA)
            rotation_world_can = data.xmat[model.body("can").id].reshape(3, 3)
            yield RenderedView(
                rgb,
                depth.astype(np.float32),
                intrinsics,
                rotation_world_can.T @ rotation,
                rotation_world_can.T @ position,
            )
