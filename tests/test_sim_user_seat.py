"""The seated user's chair is a scene parameter (the drink and raise-arm experiments seed it)."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from services.sim.config import SimConfig
from sim import layout as L
from sim.scene import SceneConfig, build_scene


def sites(cfg: SceneConfig) -> dict[str, np.ndarray]:
    model = build_scene(cfg)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return {n: data.site(n).xpos.copy() for n in ("user_head", "user_mouth", "hmd_marker")}


def test_the_user_moves_with_the_seat_and_faces_its_yaw() -> None:
    default = sites(SceneConfig(base_mode="planar"))
    moved = sites(SceneConfig(base_mode="planar", user_x=2.0, user_y=1.5, user_yaw=-2.0))
    shift = np.array([2.0 - L.USER_SEAT.x, 1.5 - L.USER_SEAT.y])
    for name in default:  # the same user, turned about the chair and carried with it: heights equal
        assert moved[name][2] == default[name][2]
    forward = moved["user_mouth"][:2] - moved["user_head"][:2]  # the mouth is ahead of the head centre
    assert abs(math.remainder(math.atan2(forward[1], forward[0]) - (-2.0), 2 * math.pi)) < 1e-6
    assert np.linalg.norm(moved["user_head"][:2] - default["user_head"][:2] - shift) < 0.5  # near the new chair
    assert SimConfig(user_x=2.0).user_x == 2.0 and SimConfig().user_yaw == L.USER_SEAT.yaw
