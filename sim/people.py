"""Seated people built from capsules: the BCI user (HMD with an ArUco marker, a forearm resting
on the armrest) and the three partners of the placing/giving set-up.

A person is built in its seat frame (x forward, y left, z up, origin on the floor under the
front edge of the seat) and placed with one body transform; only the user's right arm moves
(a shoulder hinge, so the robot can raise it), everything else is static.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from sim.layout import ARMREST_HEIGHT, SEAT_HEIGHT, Stance
from sim.meshes import add_picture_plate

CAPSULE = mujoco.mjtGeom.mjGEOM_CAPSULE
BOX = mujoco.mjtGeom.mjGEOM_BOX
SPHERE = mujoco.mjtGeom.mjGEOM_SPHERE
ELLIPSOID = mujoco.mjtGeom.mjGEOM_ELLIPSOID

SKIN = [0.85, 0.68, 0.56, 1.0]
HAIR = [0.25, 0.17, 0.1, 1.0]

HEAD_CENTRE = np.array([-0.2, 0.0, SEAT_HEIGHT + 0.70])
"""Head centre in the seat frame [m]."""
HEAD_RADIUS = 0.095
HMD_HALF = np.array([0.05, 0.095, 0.055])
"""Half extents of the HMD box (depth, width, height) [m]."""
MARKER_SIDE_M = 0.08
"""Side of the ArUco marker on the HMD, black border included [m]."""
MARKER_PLATE_M = 0.1
"""Side of the white plate the marker is printed on (1 cm quiet zone) [m]."""
SHOULDER = np.array([-0.2, 0.19, SEAT_HEIGHT + 0.48])
"""Left shoulder in the seat frame (the right one mirrors y) [m]."""


@dataclass(frozen=True)
class PersonLook:
    shirt_material: str
    trousers_material: str
    chair_material: str


def _capsule(
    body: mujoco.MjsBody,
    name: str,
    a: np.ndarray,
    b: np.ndarray,
    radius: float,
    rgba: list[float] | None = None,
    material: str = "",
) -> None:
    geom = body.add_geom(name=name, type=CAPSULE, fromto=[*a, *b], size=[radius, 0, 0])
    if material:
        geom.material = material
    elif rgba is not None:
        geom.rgba = rgba


def _box(
    body: mujoco.MjsBody,
    name: str,
    centre: list[float],
    half: list[float],
    rgba: list[float] | None = None,
    material: str = "",
) -> None:
    geom = body.add_geom(name=name, type=BOX, pos=centre, size=half)
    if material:
        geom.material = material
    elif rgba is not None:
        geom.rgba = rgba


def add_chair(body: mujoco.MjsBody, prefix: str, material: str, armrests: bool) -> None:
    """A chair in the seat frame: seat, backrest, four legs and optional armrests."""
    s = SEAT_HEIGHT
    _box(body, f"{prefix}_seat", [-0.22, 0.0, s - 0.025], [0.22, 0.23, 0.025], material=material)
    _box(body, f"{prefix}_backrest", [-0.46, 0.0, s + 0.3], [0.02, 0.23, 0.3], material=material)
    for i, (x, y) in enumerate(((-0.02, 0.21), (-0.02, -0.21), (-0.42, 0.21), (-0.42, -0.21))):
        _box(body, f"{prefix}_leg{i}", [x, y, (s - 0.05) / 2], [0.02, 0.02, (s - 0.05) / 2], rgba=[0.2, 0.2, 0.22, 1])
    if armrests:
        for side, y in (("l", 0.27), ("r", -0.27)):
            _box(
                body,
                f"{prefix}_armrest_{side}",
                [-0.2, y, ARMREST_HEIGHT - 0.02],
                [0.2, 0.035, 0.02],
                material=material,
            )
            _box(
                body,
                f"{prefix}_armpost_{side}",
                [-0.05, y, (ARMREST_HEIGHT + s) / 2 - 0.02],
                [0.015, 0.015, (ARMREST_HEIGHT - s) / 2],
                rgba=[0.2, 0.2, 0.22, 1],
            )


def add_seated_body(body: mujoco.MjsBody, prefix: str, look: PersonLook, with_right_arm: bool) -> None:
    """Torso, head, legs and the left arm (static); the right arm too unless ``with_right_arm`` is
    ``False`` (the user's right arm is a separate, movable body)."""
    s = SEAT_HEIGHT
    _capsule(
        body,
        f"{prefix}_pelvis",
        np.array([-0.28, -0.1, s + 0.09]),
        np.array([-0.28, 0.1, s + 0.09]),
        0.09,
        material=look.trousers_material,
    )
    _capsule(
        body,
        f"{prefix}_torso",
        np.array([-0.27, 0.0, s + 0.15]),
        np.array([-0.22, 0.0, s + 0.42]),
        0.14,
        material=look.shirt_material,
    )
    _capsule(
        body,
        f"{prefix}_neck",
        np.array([-0.21, 0.0, s + 0.5]),
        HEAD_CENTRE - np.array([0.0, 0.0, 0.06]),
        0.045,
        rgba=SKIN,
    )
    body.add_geom(name=f"{prefix}_head", type=SPHERE, pos=HEAD_CENTRE, size=[HEAD_RADIUS, 0, 0], rgba=SKIN)
    body.add_geom(
        name=f"{prefix}_hair",
        type=ELLIPSOID,
        pos=HEAD_CENTRE + np.array([-0.02, 0.0, 0.03]),
        size=[0.095, 0.098, 0.085],
        rgba=HAIR,
    )
    for side, y in (("l", 0.1), ("r", -0.1)):
        hip, knee, ankle = np.array([-0.26, y, s + 0.08]), np.array([0.08, y, s + 0.06]), np.array([0.1, y, 0.09])
        _capsule(body, f"{prefix}_thigh_{side}", hip, knee, 0.075, material=look.trousers_material)
        _capsule(body, f"{prefix}_shin_{side}", knee, ankle, 0.055, material=look.trousers_material)
        _box(body, f"{prefix}_foot_{side}", [0.16, y, 0.035], [0.12, 0.045, 0.035], rgba=[0.15, 0.15, 0.17, 1])
    sides = (("l", 1.0), ("r", -1.0)) if with_right_arm else (("l", 1.0),)
    for side, sign in sides:
        add_arm_geoms(body, f"{prefix}_{side}", SHOULDER * [1, sign, 1], look.shirt_material)


def arm_points(shoulder: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Elbow, wrist and hand centre of an arm whose forearm rests on the armrest [m]."""
    elbow = np.array([shoulder[0] + 0.02, shoulder[1] + np.sign(shoulder[1]) * 0.07, ARMREST_HEIGHT + 0.04])
    wrist = elbow + np.array([0.26, 0.0, 0.0])
    hand = wrist + np.array([0.08, 0.0, -0.005])
    return elbow, wrist, hand


def add_arm_geoms(
    body: mujoco.MjsBody, prefix: str, shoulder: np.ndarray, shirt: str, origin: np.ndarray | None = None
) -> None:
    """Upper arm, forearm and hand, with the forearm resting on the armrest (geoms relative to
    ``origin``, the body's position in the seat frame)."""
    o = np.zeros(3) if origin is None else origin
    elbow, wrist, hand = arm_points(shoulder)
    _capsule(body, f"{prefix}_upper_arm", shoulder - o, elbow - o, 0.045, material=shirt)
    _capsule(body, f"{prefix}_forearm", elbow - o, wrist - o, 0.038, rgba=SKIN)
    body.add_geom(name=f"{prefix}_hand", type=ELLIPSOID, pos=hand - o, size=[0.05, 0.03, 0.018], rgba=SKIN)


def place(body: mujoco.MjsBody, stance: Stance) -> None:
    body.pos = [stance.x, stance.y, 0.0]
    body.quat = [np.cos(stance.yaw / 2), 0.0, 0.0, np.sin(stance.yaw / 2)]


def add_user(spec: mujoco.MjSpec, stance: Stance, look: PersonLook, marker_material: str) -> None:
    """The BCI user: seated, wearing an HMD whose front carries the ArUco marker; the right arm
    hangs from a shoulder hinge and its forearm rests on the armrest.

    Sites (ground truth): ``user_head`` (head centre), ``user_mouth``, ``user_forearm`` (mid
    forearm, on its top surface), ``hmd_marker`` (marker centre; x to the marker's right and y to its top
    as seen from the front, z out of the marker: ArUco's marker frame).
    """
    user = spec.worldbody.add_body(name="user")
    place(user, stance)
    add_chair(user, "user_chair", look.chair_material, armrests=True)
    add_seated_body(user, "user", look, with_right_arm=False)
    user.add_site(name="user_head", pos=HEAD_CENTRE, size=[0.01, 0, 0]).group = 5
    user.add_site(
        name="user_mouth", pos=HEAD_CENTRE + np.array([HEAD_RADIUS - 0.01, 0.0, -0.05]), size=[0.01, 0, 0]
    ).group = 5
    # HMD on the face, strap round the head
    hmd_centre = HEAD_CENTRE + np.array([HEAD_RADIUS + HMD_HALF[0] - 0.03, 0.0, 0.02])
    _box(user, "hmd", list(hmd_centre), list(HMD_HALF), rgba=[0.12, 0.12, 0.14, 1.0])
    user.add_geom(
        name="hmd_strap",
        type=ELLIPSOID,
        pos=HEAD_CENTRE + np.array([0.0, 0.0, 0.02]),
        size=[0.1, 0.1, 0.02],
        rgba=[0.1, 0.1, 0.1, 1.0],
    )
    front = hmd_centre + np.array([HMD_HALF[0] + 0.0005, 0.0, 0.0])
    # plate frame: x = the right of a viewer facing the user (the user's left), y = up,
    # z = out of the HMD (the user's forward)
    plate_quat = _quat_from_axes(x=[0.0, 1.0, 0.0], y=[0.0, 0.0, 1.0])
    add_picture_plate(spec, "hmd_marker_plate", MARKER_PLATE_M, MARKER_PLATE_M)
    plate = user.add_geom(
        name="hmd_marker",
        type=mujoco.mjtGeom.mjGEOM_MESH,
        meshname="hmd_marker_plate",
        pos=front,
        quat=plate_quat,
        material=marker_material,
    )
    plate.contype, plate.conaffinity = 0, 0
    user.add_site(name="hmd_marker", pos=front, quat=plate_quat, size=[0.01, 0, 0]).group = 5
    # the movable right arm: a hinge at the shoulder and one at the elbow, both about the user's
    # lateral axis (negative raises), in one body (see USER_ELBOW_JOINT)
    shoulder = SHOULDER * [1, -1, 1]
    arm = user.add_body(name=USER_ARM_BODY, pos=shoulder)
    arm.add_joint(name="user_shoulder", axis=[0.0, 1.0, 0.0], range=[-1.6, 0.1], damping=2.0)
    elbow, wrist, _ = arm_points(shoulder)
    arm.add_joint(name=USER_ELBOW_JOINT, pos=elbow - shoulder, axis=[0.0, 1.0, 0.0], range=[-1.3, 0.0], damping=2.0)
    add_arm_geoms(arm, "user_r", shoulder, look.shirt_material, origin=shoulder)
    mid = (elbow + wrist) / 2 - shoulder + [0.0, 0.0, 0.038]
    arm.add_site(name="user_forearm", pos=mid, size=[0.01, 0, 0]).group = 5


USER_ARM_BODY = "user_right_arm"
"""The body of the user's movable right arm (upper arm, forearm and hand geoms)."""
USER_ELBOW_JOINT = "user_elbow"
"""The elbow hinge, so the forearm can be raised about the elbow resting on the armrest (the
raise-arm experiment) and not only by swinging the whole arm forward at the shoulder. It sits in
the same body as the shoulder hinge (the arm's geoms stay one body, which the forearm templates of
``services.vision.forearm`` are recorded from), so raising the forearm about the elbow also tilts
the upper-arm capsule back about the elbow: it passes into the torso without a contact (MuJoCo
ignores parent-child contacts); the forearm, the part that is touched, seen and lifted, is right.
With both hinges the forearm point a hand holds can follow any path in the user's sagittal plane."""


def add_forearm_grips(spec: mujoco.MjSpec, hand_bodies: dict[str, str]) -> None:
    """One inactive ``connect`` equality per robot hand and the user's arm
    (``grip_{hand}_user_forearm``): :mod:`services.sim.grasp` activates it when a closing hand
    presses the forearm, pinning the touched point to the hand (the arm's orientation stays free)."""
    for hand, body in hand_bodies.items():
        eq = spec.add_equality(
            name=forearm_grip_name(hand),
            type=mujoco.mjtEq.mjEQ_CONNECT,
            objtype=mujoco.mjtObj.mjOBJ_BODY,
            name1=body,
            name2=USER_ARM_BODY,
            active=False,
        )
        eq.solref = [0.02, 1.0]


def forearm_grip_name(hand: str) -> str:
    return f"grip_{hand}_user_forearm"


def add_partner(spec: mujoco.MjSpec, name: str, stance: Stance, look: PersonLook) -> None:
    """A seated partner of the placing/giving set-up (static); site ``{name}_head``, ``{name}_hand``."""
    body = spec.worldbody.add_body(name=f"partner_{name}")
    place(body, stance)
    prefix = f"partner_{name}"
    add_chair(body, f"{prefix}_chair", look.chair_material, armrests=False)
    add_seated_body(body, prefix, look, with_right_arm=True)
    body.add_site(name=f"{prefix}_head", pos=HEAD_CENTRE, size=[0.01, 0, 0]).group = 5
    _, _, hand = arm_points(SHOULDER * [1, -1, 1])
    body.add_site(name=f"{prefix}_hand", pos=hand, size=[0.01, 0, 0]).group = 5


def _quat_from_axes(x: list[float], y: list[float]) -> list[float]:
    """MuJoCo quaternion ``[w, x, y, z]`` of the frame with the given x and y axes (in the parent)."""
    xa, ya = np.asarray(x, float), np.asarray(y, float)
    za = np.cross(xa, ya)
    rot = np.column_stack([xa, ya, za]).reshape(-1)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rot)
    return list(quat)
