"""The distractor cans: opt-in, the default scene unchanged, same size as the can, other artwork."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np

from services.sim.physics import Simulation
from sim import layout as L
from sim.distractors import DISTRACTOR_BODIES, OTHER_ARTWORK, SHARED_ARTWORK, other_artwork_label, shared_artwork_label
from sim.scene import SceneConfig, build_scene
from sim.textures import can_label_texture


def test_distractors_are_off_by_default_and_add_only_two_cans_when_on() -> None:
    plain, with_cans = (
        build_scene(SceneConfig(base_mode="planar")),
        build_scene(SceneConfig(base_mode="planar", distractor_cans=True)),
    )
    names = {plain.body(i).name for i in range(plain.nbody)}
    extra = {with_cans.body(i).name for i in range(with_cans.nbody)} - names
    assert not names & set(DISTRACTOR_BODIES)
    assert extra == set(DISTRACTOR_BODIES)
    for i in range(plain.nbody):  # everything else stands where it stood
        assert np.array_equal(plain.body_pos[i], with_cans.body_pos[with_cans.body(plain.body(i).name).id])
    for name in DISTRACTOR_BODIES:  # the can's size
        geom = with_cans.geom(f"{name}_collision")
        assert np.allclose(geom.size[:2], [L.CAN_RADIUS, L.CAN_HEIGHT / 2])


def test_the_distractors_stand_on_the_desk() -> None:
    sim = Simulation(SceneConfig(base_mode="planar", distractor_cans=True))
    sim.step(round(0.5 / sim.timestep_s))
    for name in DISTRACTOR_BODIES:
        z = sim.data.site_xpos[sim.model.site(name).id][2]
        assert abs(z - (L.DESK_TOP_Z + L.CAN_HEIGHT / 2)) < 0.003, f"{name} at z {z:.3f}"
        up = sim.data.xmat[sim.model.body(name).id].reshape(3, 3)[:, 2]
        assert up[2] > 0.999


def test_the_shared_label_is_the_cans_above_the_middle_and_its_own_below() -> None:
    can, shared, other = can_label_texture(0), shared_artwork_label(0), other_artwork_label(0)
    half = can.shape[0] // 2
    assert np.array_equal(shared[:half], can[:half])
    assert np.mean(np.any(shared[half:-10] != can[half:-10], axis=2)) > 0.9
    assert np.mean(np.any(other[10:-10] != can[10:-10], axis=2)) > 0.9


def test_textures_come_from_the_seed() -> None:
    assert np.array_equal(other_artwork_label(3), other_artwork_label(3))
    assert not np.array_equal(other_artwork_label(3), other_artwork_label(4))
    spec_names = [OTHER_ARTWORK, SHARED_ARTWORK]
    model = build_scene(SceneConfig(distractor_cans=True))
    for name in spec_names:
        assert model.material(f"{name}_label").id >= 0
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, SHARED_ARTWORK) >= 0
