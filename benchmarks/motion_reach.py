"""Can the iCub's right wrist reach the six goals of seed 000? A geometry figure, not a speed one.

For each action's final wrist point (:func:`services.motion.scene_geometry.robot_targets`, the
robot at ``ACTOR_STANCE`` on the planar base) it solves damped-least-squares IK of the
``r_wrist_ft`` site (the sim tests' helper ``tests/sim_reach.py``, several seeds) with

- ``arm``: the seven arm joints, torso at rest;
- ``arm+torso``: arm and torso free (as iKin's chain);
- ``arm, human torso``: the arm only, the torso held where the human model ends (fitted on
  ``--trials`` generated demonstrations per action, seed 0), as the human-like controller would.

Run::

    python benchmarks/motion_reach.py [--trials 10] [--json PATH]

Prints the residual wrist error [mm] per action and configuration (0: reached) and the torso
angles the free IK chose [deg].
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from sim_reach import solve_site_ik

from services.motion.actions import ALL_ACTIONS
from services.motion.demonstrations.generator import generate_demonstrations
from services.motion.human_model import HumanMotionModel
from services.motion.icub_joint_map import TORSO_JOINTS, torso_joints
from services.motion.scene_geometry import robot_targets, world_to_chest
from services.sim.physics import Simulation
from sim import layout as L
from sim.joints import LIMB_JOINTS
from sim.scene import SceneConfig


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--trials", type=int, default=10)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    sim = Simulation(SceneConfig.at(L.ACTOR_STANCE, base_mode="planar"))
    mujoco.mj_forward(sim.model, sim.data)
    origin = -world_to_chest(np.zeros(3))  # chest frame → world: the stance has yaw 0 (checked below)
    if abs(L.ACTOR_STANCE.yaw) > 1e-12:
        raise SystemExit("this script assumes the actor stance faces world +x")
    human = HumanMotionModel().fit(generate_demonstrations(args.trials, seed=0))
    arm, torso = LIMB_JOINTS["right_arm"], LIMB_JOINTS["torso"]
    results: dict[str, dict[str, float]] = {}
    print(
        f"{'action':13s} {'arm':>8s} {'arm+torso':>10s} {'arm, human torso':>17s}  free-IK torso (pitch, roll, yaw) deg"
    )
    for action in ALL_ACTIONS:
        goal = origin + robot_targets(action).wrist_goal_m
        _, err_arm = solve_site_ik(sim, "r_wrist_ft", arm, goal, seeds=8, iterations=200)
        solution, err_free = solve_site_ik(sim, "r_wrist_ft", arm + torso, goal, seeds=8, iterations=200)
        held = torso_joints(human.trajectory(action).torso_xyzw[-1:])[0]
        for name, value in zip(TORSO_JOINTS, held, strict=True):
            sim.data.qpos[sim.model.jnt_qposadr[sim.model.joint(name).id]] = value
        mujoco.mj_forward(sim.model, sim.data)
        _, err_human = solve_site_ik(sim, "r_wrist_ft", arm, goal, seeds=8, iterations=200)
        sim.reset()
        mujoco.mj_forward(sim.model, sim.data)
        free_torso = [float(np.rad2deg(solution[n])) for n in TORSO_JOINTS]
        results[action.key] = {
            "arm_mm": 1e3 * err_arm,
            "arm_torso_mm": 1e3 * err_free,
            "arm_human_torso_mm": 1e3 * err_human,
            "free_torso_deg": free_torso,  # type: ignore[dict-item]
            "human_torso_deg": [float(v) for v in np.rad2deg(held)],  # type: ignore[dict-item]
        }
        print(
            f"{action.key:13s} {1e3 * err_arm:8.1f} {1e3 * err_free:10.1f} {1e3 * err_human:17.1f}  "
            + ", ".join(f"{v:.1f}" for v in free_torso)
        )
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
