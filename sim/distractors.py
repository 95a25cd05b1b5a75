"""Distractor cans: the can's size and shape with other artwork, for testing that vision takes
no other can for the can. Opt-in (``SceneConfig(distractor_cans=True)``); the default scene has none.

- ``can_other_artwork``: the same size, a label of its own (blue, other shapes and words);
- ``can_shared_artwork``: the same brand: the upper half of its label is the can's own (the
  "SURROGATE" logo band), the lower half differs (another flavour).

Both stand on the desk beside the can, as free bodies with the can's mass and collision
cylinder; site ``<name>`` marks each centre (ground truth).
"""

from __future__ import annotations

import cv2
import mujoco
import numpy as np

from sim import layout as L
from sim.meshes import add_label_cylinder
from sim.textures import can_label_texture

OTHER_ARTWORK = "can_other_artwork"
SHARED_ARTWORK = "can_shared_artwork"
DISTRACTOR_BODIES = (OTHER_ARTWORK, SHARED_ARTWORK)
DISTRACTOR_XY: dict[str, tuple[float, float]] = {OTHER_ARTWORK: (0.97, 0.10), SHARED_ARTWORK: (1.05, -0.33)}
"""Where each distractor stands on the desk [m] (the can is at :data:`sim.layout.CAN_XY`)."""


def other_artwork_label(seed: int, width: int = 512, height: int = 256) -> np.ndarray:
    """A label unlike the can's: blue body, yellow zig-zag, squares and other words (RGB uint8)."""
    rng = np.random.default_rng(seed + 7001)
    img = np.zeros((height, width, 3), np.uint8)
    img[:] = (30, 70, 190)
    xs = np.arange(0, width + 32, 32)
    zigzag = np.column_stack([xs, np.where(np.arange(len(xs)) % 2 == 0, height // 2 - 30, height // 2 + 30)])
    cv2.polylines(img, [zigzag.astype(np.int32)], False, (250, 215, 40), 14)
    for _ in range(14):
        x, y = int(rng.integers(0, width)), int(rng.integers(0, height))
        side = int(rng.integers(8, 30))
        colour = tuple(int(c) for c in rng.integers(0, 255, 3))
        cv2.rectangle(img, (x, y), (x + side, y + side), colour, -1)
    cv2.putText(img, "AQUAVITA", (40, height // 3), cv2.FONT_HERSHEY_TRIPLEX, 1.5, (255, 255, 255), 3)
    cv2.putText(img, "tonic", (width // 2 + 30, int(0.85 * height)), cv2.FONT_HERSHEY_SIMPLEX, 1.4, (250, 215, 40), 3)
    img[:10] = img[-10:] = (180, 180, 185)
    return img


def shared_artwork_label(seed: int, width: int = 512, height: int = 256) -> np.ndarray:
    """The can's label (:func:`sim.textures.can_label_texture` of ``seed``) above its middle row,
    a lower half of its own below (dark body, green blobs, "zero")."""
    img = can_label_texture(seed, width, height).copy()
    rng = np.random.default_rng(seed + 7002)
    lower = img[height // 2 :]
    lower[:] = (25, 25, 30)
    for _ in range(10):
        centre = (int(rng.integers(0, width)), int(rng.integers(0, height // 2)))
        colour = (int(rng.integers(0, 80)), int(rng.integers(150, 255)), int(rng.integers(0, 120)))
        cv2.circle(lower, centre, int(rng.integers(5, 20)), colour, -1)
    cv2.putText(
        lower, "zero", (width // 2 + 40, int(0.7 * (height // 2))), cv2.FONT_HERSHEY_SIMPLEX, 1.4, (255, 255, 255), 3
    )
    lower[-10:] = (180, 180, 185)
    return img


def add_distractor_cans(spec: mujoco.MjSpec, seed: int) -> None:
    """Add both distractor cans on the desk (call before collision classes are assigned)."""
    from sim.world import add_texture_material  # sim.world imports nothing from here

    add_label_cylinder(spec, "distractor_can_mesh", L.CAN_RADIUS, L.CAN_HEIGHT)
    labels = {OTHER_ARTWORK: other_artwork_label(seed), SHARED_ARTWORK: shared_artwork_label(seed)}
    for name, label in labels.items():
        material = add_texture_material(spec, f"{name}_label", label, specular=0.4)
        x, y = DISTRACTOR_XY[name]
        body = spec.worldbody.add_body(name=name, pos=[x, y, L.DESK_TOP_Z + L.CAN_HEIGHT / 2])
        body.add_freejoint(name=f"{name}_free")
        collide = body.add_geom(
            name=f"{name}_collision",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[L.CAN_RADIUS, L.CAN_HEIGHT / 2, 0],
            mass=L.CAN_MASS_KG,
            rgba=[0.2, 0.2, 0.8, 1],
        )
        collide.group = 3
        collide.friction = [1.0, 0.01, 0.001]
        visual = body.add_geom(
            name=f"{name}_visual", type=mujoco.mjtGeom.mjGEOM_MESH, meshname="distractor_can_mesh", material=material
        )
        visual.contype, visual.conaffinity, visual.mass = 0, 0, 0.0
        body.add_site(name=name, size=[0.01, 0, 0]).group = 5
