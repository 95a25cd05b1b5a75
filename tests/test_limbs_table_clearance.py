"""The planned right hand stays clear of the round table along every action's plan (both styles).

The wrist's start (``OBJECT_START_ROBOT_M``) once put the hand 15-32 mm inside the table's top in
all twelve plans; the table then held the arm off its reference at onset. Checked in the
kinematic model (the sim's own MuJoCo model, the table included) by its contacts at every 5th
sample of each plan.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from limb_fixtures import planner

from services.motion.actions import ALL_ACTIONS
from sim.joints import LIMB_JOINTS


@pytest.mark.parametrize("style", ["human_like", "minimum_jerk"])
def test_the_right_hand_never_touches_the_table(style: str) -> None:
    p = planner()
    kin = p.kinematics
    m, d = kin.model, kin.data
    hand_bodies = {i for i in range(m.nbody) if m.body(i).name.startswith("r_")}
    names = LIMB_JOINTS["torso"] + LIMB_JOINTS["right_arm"]
    touching = []
    try:
        for action in ALL_ACTIONS:
            plan = p.plan(action, style, 0)
            q = np.hstack([plan.joints_rad["torso"], plan.joints_rad["right_arm"]])
            for k in range(0, len(q), 5):
                kin.set_joints(dict(zip(names, q[k], strict=True)))
                mujoco.mj_forward(m, d)
                for c in d.contact[: d.ncon]:
                    robot_side = (m.geom_bodyid[c.geom1] in hand_bodies) != (m.geom_bodyid[c.geom2] in hand_bodies)
                    table = "table" in f"{m.geom(c.geom1).name} {m.geom(c.geom2).name}"
                    if robot_side and table:
                        touching.append((action.key, k, round(1e3 * float(c.dist), 1)))
    finally:
        kin.reset()
    assert not touching, f"(action, sample, penetration [mm]) of the right arm in the table: {touching[:10]}"
