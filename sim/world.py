"""The room and its props: textured walls and floor, the desk with the can, the second table, the
round table of the placing/giving set-up, the people, lights and the overview camera."""

from __future__ import annotations

import mujoco
import numpy as np

from sim import layout as L
from sim.meshes import add_label_cylinder
from sim.people import PersonLook, add_partner, add_user
from sim.textures import (
    aruco_marker_image,
    can_label_texture,
    cloth_texture,
    floor_texture,
    wall_texture,
    wood_texture,
)

BOX = mujoco.mjtGeom.mjGEOM_BOX
CYLINDER = mujoco.mjtGeom.mjGEOM_CYLINDER
CAN_BODY = "can"
OVERVIEW_CAMERA = "overview"


def add_texture_material(
    spec: mujoco.MjSpec,
    name: str,
    image: np.ndarray,
    repeat: tuple[float, float] = (1, 1),
    uniform: bool = False,
    specular: float = 0.1,
) -> str:
    """Register ``image`` (RGB uint8, shape (h, w, 3)) as texture + material ``name``."""
    height, width = image.shape[:2]
    tex = spec.add_texture(name=name, type=mujoco.mjtTexture.mjTEXTURE_2D, width=width, height=height, nchannel=3)
    tex.data = np.ascontiguousarray(image, dtype=np.uint8).tobytes()
    mat = spec.add_material(name=name, texrepeat=list(repeat), texuniform=uniform, specular=specular)
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = name
    return name


def add_room(spec: mujoco.MjSpec, seed: int) -> None:
    """Floor and four walls, each wall with its own texture (no two look alike)."""
    floor = add_texture_material(spec, "floor", floor_texture(seed), repeat=(1.0, 1.0), uniform=True)
    (x0, x1), (y0, y1) = L.ROOM_X, L.ROOM_Y
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    spec.worldbody.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        pos=[cx, cy, 0.0],
        size=[(x1 - x0) / 2, (y1 - y0) / 2, 0.05],
        material=floor,
    )
    h = L.WALL_HEIGHT
    # walls are planes facing into the room: a 2D texture on a box side is projected from above
    # (streaks), a plane maps it in its own x-y
    walls = {  # name: (centre on the floor line, inward normal, half width)
        "wall_north": ([x1, cy], [-1.0, 0.0], (y1 - y0) / 2),
        "wall_south": ([x0, cy], [1.0, 0.0], (y1 - y0) / 2),
        "wall_west": ([cx, y1], [0.0, -1.0], (x1 - x0) / 2),
        "wall_east": ([cx, y0], [0.0, 1.0], (x1 - x0) / 2),
    }
    for i, (name, (xy, normal, half_width)) in enumerate(walls.items()):
        material = add_texture_material(spec, name, wall_texture(seed * 10 + i), repeat=(0.6, 0.6), uniform=True)
        z_axis = np.array([normal[0], normal[1], 0.0])
        y_axis = np.array([0.0, 0.0, 1.0])
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, np.column_stack([np.cross(y_axis, z_axis), y_axis, z_axis]).reshape(-1))
        spec.worldbody.add_geom(
            name=name,
            type=mujoco.mjtGeom.mjGEOM_PLANE,
            pos=[xy[0], xy[1], h / 2],
            quat=list(quat),
            size=[half_width, h / 2, 0.05],
            material=material,
        )
    ceiling = add_texture_material(
        spec, "ceiling", wall_texture(seed + 99, base_rgb=(225, 225, 220)), repeat=(0.4, 0.4), uniform=True
    )
    # a plane is visible from its +z side only: turn it to face down
    spec.worldbody.add_geom(
        name="ceiling",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        pos=[cx, cy, h],
        quat=[0.0, 1.0, 0.0, 0.0],
        size=[(x1 - x0) / 2, (y1 - y0) / 2, 0.05],
        material=ceiling,
        contype=0,
        conaffinity=0,
    )


def add_table(
    spec: mujoco.MjSpec,
    name: str,
    centre: tuple[float, float],
    size: tuple[float, float],
    top_z: float,
    material: str,
    round_: bool = False,
) -> None:
    """A table with legs, static; ``size`` is (x, y) extents or (diameter, diameter) if round."""
    body = spec.worldbody.add_body(name=name, pos=[centre[0], centre[1], 0.0])
    thickness = 0.03
    if round_:
        body.add_geom(
            name=f"{name}_top",
            type=CYLINDER,
            pos=[0, 0, top_z - thickness / 2],
            size=[size[0] / 2, thickness / 2, 0],
            material=material,
        )
        body.add_geom(
            name=f"{name}_leg",
            type=CYLINDER,
            pos=[0, 0, (top_z - thickness) / 2],
            size=[0.04, (top_z - thickness) / 2, 0],
            rgba=[0.25, 0.25, 0.27, 1],
        )
        body.add_geom(
            name=f"{name}_foot", type=CYLINDER, pos=[0, 0, 0.01], size=[0.25, 0.01, 0], rgba=[0.25, 0.25, 0.27, 1]
        )
        return
    hx, hy = size[0] / 2, size[1] / 2
    body.add_geom(
        name=f"{name}_top", type=BOX, pos=[0, 0, top_z - thickness / 2], size=[hx, hy, thickness / 2], material=material
    )
    leg_h = (top_z - thickness) / 2
    for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        body.add_geom(
            name=f"{name}_leg{i}",
            type=BOX,
            pos=[sx * (hx - 0.03), sy * (hy - 0.03), leg_h],
            size=[0.02, 0.02, leg_h],
            rgba=[0.3, 0.22, 0.15, 1],
        )


def add_can(spec: mujoco.MjSpec, seed: int, xy: tuple[float, float], z_bottom: float) -> None:
    """The textured drink can: a free body, mass :data:`sim.layout.CAN_MASS_KG`.

    Collision is a primitive cylinder (fast, exact); the visual is a mesh that carries the label.
    Site ``can`` marks the can's centre (ground truth).
    """
    label = add_texture_material(spec, "can_label", can_label_texture(seed), specular=0.4)
    add_label_cylinder(spec, "can_mesh", L.CAN_RADIUS, L.CAN_HEIGHT)
    body = spec.worldbody.add_body(name=CAN_BODY, pos=[xy[0], xy[1], z_bottom + L.CAN_HEIGHT / 2])
    body.add_freejoint(name="can_free")
    collide = body.add_geom(
        name="can_collision",
        type=CYLINDER,
        size=[L.CAN_RADIUS, L.CAN_HEIGHT / 2, 0],
        mass=L.CAN_MASS_KG,
        rgba=[0.8, 0.1, 0.1, 1],
    )
    collide.group = 3
    collide.friction = [1.0, 0.01, 0.001]
    visual = body.add_geom(name="can_visual", type=mujoco.mjtGeom.mjGEOM_MESH, meshname="can_mesh", material=label)
    visual.contype, visual.conaffinity, visual.mass = 0, 0, 0.0
    body.add_site(name="can", size=[0.01, 0, 0]).group = 5


def add_lights_and_overview(spec: mujoco.MjSpec) -> None:
    """Two soft directional lights (no shadows: each costs ~65 ms/frame in software rendering)
    and a camera looking at the whole scene from a corner of the room."""
    for name, direction in (("sun_a", [0.3, 0.2, -1.0]), ("sun_b", [-0.4, -0.3, -1.0])):
        light = spec.worldbody.add_light(name=name, pos=[1.0, 0.0, 2.4], dir=direction, castshadow=False)
        light.type = mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
        light.diffuse = [0.45, 0.45, 0.43]
        light.ambient = [0.12, 0.12, 0.12]
    eye = np.array([L.ROOM_X[0] + 0.3, L.ROOM_Y[0] + 0.4, 2.3])
    target = np.array([1.6, 0.1, 0.4])
    spec.worldbody.add_camera(name=OVERVIEW_CAMERA, pos=list(eye), quat=look_at_quat(eye, target), fovy=70.0)


def look_at_quat(eye: np.ndarray, target: np.ndarray) -> list[float]:
    """MuJoCo camera orientation (looks along −z, y up) at ``eye`` facing ``target``, world z up."""
    back = eye - target
    back /= np.linalg.norm(back)
    right = np.cross([0.0, 0.0, 1.0], back)
    right /= np.linalg.norm(right)
    up = np.cross(back, right)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.column_stack([right, up, back]).reshape(-1))
    return list(quat)


def add_world(spec: mujoco.MjSpec, seed: int, user_seat: L.Stance = L.USER_SEAT) -> None:
    """Everything but the robot."""
    add_room(spec, seed)
    desk = add_texture_material(
        spec, "desk_laminate", wood_texture(seed + 1, rgb=(225, 225, 215)), uniform=True, repeat=(2, 2)
    )
    dark = add_texture_material(
        spec, "table_wood", wood_texture(seed + 2, rgb=(110, 80, 55)), uniform=True, repeat=(2, 2)
    )
    pale = add_texture_material(
        spec, "round_wood", wood_texture(seed + 3, rgb=(200, 170, 120)), uniform=True, repeat=(2, 2)
    )
    add_table(spec, "desk", L.DESK_CENTRE, L.DESK_SIZE, L.DESK_TOP_Z, desk)
    add_table(spec, "second_table", L.SECOND_TABLE_CENTRE, L.SECOND_TABLE_SIZE, L.SECOND_TABLE_TOP_Z, dark)
    diameter = 2 * L.ROUND_TABLE_RADIUS
    add_table(spec, "round_table", L.ROUND_TABLE_CENTRE, (diameter, diameter), L.ROUND_TABLE_TOP_Z, pale, round_=True)
    add_can(spec, seed, L.CAN_XY, L.DESK_TOP_Z)
    for name in L.PLACING_BEARINGS_RAD:
        x, y, z = L.placing_spot(name)
        spot = spec.worldbody.add_geom(
            name=f"spot_{name}",
            type=CYLINDER,
            pos=[x, y, z + 0.0005],
            size=[0.045, 0.0005, 0],
            rgba=[0.1, 0.45, 0.85, 1],
        )
        spot.contype, spot.conaffinity = 0, 0
        spec.worldbody.add_site(name=f"spot_{name}", pos=[x, y, z], size=[0.01, 0, 0]).group = 5
    marker = add_texture_material(spec, "hmd_marker", aruco_marker_image(), specular=0.0)
    chair = add_texture_material(spec, "chair_fabric", cloth_texture(seed + 4, (60, 70, 90)))
    looks = [
        PersonLook(
            add_texture_material(spec, f"shirt_{i}", cloth_texture(seed + 10 + i, rgb)),
            add_texture_material(spec, f"trousers_{i}", cloth_texture(seed + 20 + i, (50, 55, 80))),
            chair,
        )
        for i, rgb in enumerate([(40, 120, 70), (170, 60, 50), (200, 170, 60), (70, 90, 170)])
    ]
    add_user(spec, user_seat, looks[0], marker)
    for look, name in zip(looks[1:], L.PARTNER_BEARINGS_RAD, strict=True):
        add_partner(spec, name, L.partner_seat(name), look)
    add_lights_and_overview(spec)
