"""The forearm grip of the sim (raise-arm): an armed hand pressing the user's forearm from above
(through it: the press stops where the arm meets it) holds it where it pressed, lifting the hand raises that point of the forearm (the arm turning about
its elbow and shoulder hinges) by more than 10 cm and keeps it there 5 s, and lowering it
and letting go leaves it on the armrest.

The robot stands at the planner's M* for the forearm (0.35 m to its right, facing it) and moves
its palm by position IK (no controller of the project): where its hand first presses the arm is
where it grips, so the figures are of the gripped point."""

from __future__ import annotations

import numpy as np
from sim_reach import move_to, solve_site_ik

from services.sim.grasp import FOREARM, ContactGrasp
from services.sim.physics import Simulation
from sim import layout as L
from sim.joints import LIMB_JOINTS
from sim.scene import SceneConfig

STANDOFF_M = 0.35
"""The robot stands this far to the right of the forearm, facing it (the planner's M*)."""
ARM = LIMB_JOINTS["right_arm"] + LIMB_JOINTS["torso"]
PALM_DOWN = (np.array([0.0, -1.0, 0.0]), np.array([0.0, 0.0, -1.0]))  # the palm normal is the hand's −y
PAD_BELOW_PALM_SITE_M = 0.035
LIFT_M = 0.15
"""The planner's lift (``ArmParams.lift_m``)."""


def _site(sim: Simulation, name: str) -> np.ndarray:
    return sim.data.site_xpos[sim.model.site(name).id].copy()


def forearm_under_the_palm() -> tuple[Simulation, np.ndarray]:
    """The robot at the forearm's M* with its palm 6 cm above the forearm's top (the
    ``user_forearm`` site), and that point [m]."""
    probe = Simulation(SceneConfig.at(L.DESK_STANCE, base_mode="planar"))
    forearm = _site(probe, "user_forearm")
    yaw = L.USER_SEAT.yaw - np.pi / 2  # the user's right
    right = np.array([np.cos(yaw), np.sin(yaw)])
    x, y = forearm[:2] + STANDOFF_M * right
    sim = Simulation(SceneConfig.at(L.Stance(float(x), float(y), float(yaw + np.pi)), base_mode="planar"))
    sim.step(round(1.0 / sim.timestep_s))  # let the start transient die out
    top = _site(sim, "user_forearm")
    posture, err = solve_site_ik(
        sim, "r_palm", ARM, top + np.array([0.0, 0.0, 0.06 - PAD_BELOW_PALM_SITE_M]), *PALM_DOWN
    )
    assert err < 5e-3, f"IK misses the point above the forearm by {1000 * err:.1f} mm"
    move_to(sim, posture, 1.5, settle_s=0.5)
    return sim, top


def test_forearm_is_gripped_raised_10_cm_held_5_s_and_released() -> None:
    sim, top = forearm_under_the_palm()
    d = sim.data
    grasp = ContactGrasp(sim.model, "right")
    pad_on_top = top - np.array([0.0, 0.0, PAD_BELOW_PALM_SITE_M])
    sim.step(round(0.2 / sim.timestep_s))
    assert grasp.phase == "open" and grasp.holding == ""  # not armed: nothing held
    grasp.command("grasp", d)
    posture, _ = solve_site_ik(sim, "r_palm", ARM, pad_on_top + np.array([0.0, 0.0, -0.03]), *PALM_DOWN)
    move_to(sim, posture, 0.8, each_step=lambda: grasp.update(d))
    pressed = posture
    assert grasp.phase == "holding" and grasp.holding == FOREARM

    def gripped() -> np.ndarray:  # the forearm's point the hand closed on [m, world]
        point = grasp.gripped_point(d)
        assert point is not None
        return point

    start = gripped()
    posture, err = solve_site_ik(sim, "r_palm", ARM, _site(sim, "r_palm") + np.array([0.0, 0.0, LIFT_M]))
    assert err < 5e-3, f"IK misses the lifted point by {1000 * err:.1f} mm"
    move_to(sim, posture, 1.5)
    lifted = gripped()[2] - start[2]
    assert lifted >= 0.10, f"forearm raised only {1000 * lifted:.1f} mm"
    heights = []
    for _ in range(50):  # hold 5 s
        sim.step(round(0.1 / sim.timestep_s))
        heights.append(gripped()[2] - start[2])
    assert min(heights) >= 0.10, f"the forearm sank to {1000 * min(heights):.1f} mm while held"
    move_to(sim, pressed, 1.5)  # lower it, as the planner does, then let go
    grasp.command("release", d)
    sim.step(round(1.0 / sim.timestep_s))
    assert grasp.holding == "" and grasp.gripped_point(d) is None
    assert _site(sim, "user_forearm")[2] - top[2] < 0.04  # down again (on the hand where the press stopped)
    print(
        f"forearm grip: {1000 * np.linalg.norm(start - top):.0f} mm from the mid-forearm, raised {1000 * lifted:.1f} mm, held {1000 * min(heights):.1f}-{1000 * max(heights):.1f} mm"
    )
