"""From how far can the iCub reach the seated user's mouth and forearm? The geometry behind the
planner's comfort radius R and the distance of M* (docs/planner.md). A geometry figure, not speed.

The robot (planar base, the sim's model) is put at M* facing the target from the user's ``left``,
``right`` or ``front`` at a horizontal distance ``d`` from it, and damped-least-squares IK (the sim
tests' helper ``tests/sim_reach.py``, position only, several seeds) places the right palm site
``r_palm`` (the grip) at:

- ``straw``: the grip under the mouth by the straw offset (``STRAW_TIP_FROM_GRIP_M``: the straw's
  tip at the mouth, the can upright);
- ``forearm``: above the user's right forearm by the touch clearance (the raise-arm's first
  waypoint), and the lifted waypoint (touch point + 15 cm);

with the right arm only (torso at rest) and with arm + torso. A reach counts when the residual
error is ≤ 2 cm and the robot touches neither the user nor the chair (MuJoCo contacts at the
solution). Run::

    python benchmarks/planner_reach.py [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from sim_reach import solve_site_ik

from services.planner.geometry import Pose2D
from services.planner.interaction import STRAW_TIP_FROM_GRIP_M
from services.planner.targeted import TargetedParams, desired_pose
from services.sim.physics import Simulation
from sim import layout as L
from sim.joints import LIMB_JOINTS
from sim.scene import SceneConfig

SITE = "r_palm"
CLEARANCE_M, LIFT_M, PRESS_M = 0.08, 0.15, 0.03
DISTANCES_M = [round(0.25 + 0.05 * i, 2) for i in range(11)]


def _place_robot(sim: Simulation, d: mujoco.MjData, pose: Pose2D) -> None:
    start = L.ROBOT_START
    for joint, value in zip(
        ("base_x", "base_y", "base_yaw"), (pose.x - start.x, pose.y - start.y, pose.theta - start.yaw), strict=True
    ):
        d.qpos[sim.model.jnt_qposadr[sim.model.joint(joint).id]] = value


ARM_PARTS = ("shoulder", "elbow", "forearm", "wrist", "hand", "palm")


def _contacts(sim: Simulation, qpos: np.ndarray) -> list[tuple[str, str, float]]:
    """(robot body, user geom, penetration [m]) of every contact between the robot and the user or
    the chair at ``qpos``."""
    m = sim.model
    d = mujoco.MjData(m)
    d.qpos[:] = qpos
    mujoco.mj_forward(m, d)
    robot_root = m.body("root_link").id
    out = []
    for c in d.contact[: d.ncon]:
        for mine, theirs in ((c.geom1, c.geom2), (c.geom2, c.geom1)):
            # the static user is fused into the world body: tell its geoms by name
            if m.body_rootid[m.geom_bodyid[mine]] == robot_root and m.geom(theirs).name.startswith(("user", "hmd")):
                out.append((m.body(m.geom_bodyid[mine]).name, m.geom(theirs).name, -float(c.dist)))
    return out


def _body_clear(sim: Simulation, qpos: np.ndarray) -> bool:
    """No contact with the user or the chair but by the arms (which the reach then moves)."""
    return not any(not any(p in body for p in ARM_PARTS) for body, _, _ in _contacts(sim, qpos))


def _solve(sim: Simulation, joints: tuple[str, ...], targets: list[np.ndarray], starts: int) -> tuple[float, float]:
    """Best residual error [m] over ``starts`` random IK starts whose solutions for every target
    leave the reaching arm and torso clear of the user (the other arm is assumed tucked away), and
    the best error ignoring contacts."""
    m = sim.model
    qadr = [m.jnt_qposadr[m.joint(j).id] for j in joints]
    rng = np.random.default_rng(0)
    lo = np.array([sim.joint_limits[j][0] for j in joints])
    hi = np.array([sim.joint_limits[j][1] for j in joints])
    base = sim.data.qpos.copy()
    best_clear, best_any = math.inf, math.inf
    for start in range(starts):
        errors, clear = [], True
        for target in targets:
            sim.data.qpos[:] = base
            sim.data.qpos[qadr] = base[qadr] if start == 0 else rng.uniform(lo, hi)
            solution, error = solve_site_ik(sim, SITE, joints, target, seeds=1, iterations=200)
            q = base.copy()
            q[qadr] = [solution[j] for j in joints]
            errors.append(error)
            chain_bodies = {m.body(m.jnt_bodyid[m.joint(j).id]).name for j in joints}
            clear = clear and not any(
                body in chain_bodies or body.startswith(("r_", "torso", "chest"))
                for body, _, _ in _contacts(sim, q)
                if not body.startswith("l_")
            )
        sim.data.qpos[:] = base
        best_any = min(best_any, max(errors))
        if clear:
            best_clear = min(best_clear, max(errors))
    return best_clear, best_any


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", type=Path, default=Path("benchmarks/results/planner_reach.json"))
    parser.add_argument("--starts", type=int, default=6, help="random IK starts per target")
    parser.add_argument("--distances", type=float, nargs="+", default=DISTANCES_M, help="distances d of M* [m]")
    parser.add_argument(
        "--sides",
        nargs="+",
        default=["left", "right", "front", "front_right"],
        choices=["left", "right", "front", "front_left", "front_right"],
    )
    parser.add_argument(
        "--straw",
        type=float,
        nargs=3,
        default=STRAW_TIP_FROM_GRIP_M.tolist(),
        metavar=("X", "Y", "Z"),
        help="straw tip from the grip in M [m] (a longer drinking tube: a larger offset)",
    )
    parser.add_argument("--cases", nargs="+", default=["straw", "forearm"], choices=["straw", "forearm"])
    args = parser.parse_args(argv)
    sim = Simulation(SceneConfig.at(L.ROBOT_START, base_mode="planar"))
    mujoco.mj_forward(sim.model, sim.data)
    home = sim.data.qpos.copy()
    mouth = sim.data.site("user_mouth").xpos.copy()
    head = sim.data.site("user_head").xpos.copy()
    forearm = sim.data.site("user_forearm").xpos.copy()
    shoulder = sim.data.body("r_shoulder_1").xpos.copy()
    print(f"mouth at {mouth.round(3)} m, head centre {head.round(3)}, right forearm top {forearm.round(3)}")
    print(f"robot right shoulder {shoulder.round(3)} m (robot at the origin), palm site {SITE}")
    seat_yaw = L.USER_SEAT.yaw
    arm, torso = LIMB_JOINTS["right_arm"], LIMB_JOINTS["torso"]
    chains = {"arm": tuple(arm), "arm+torso": tuple(torso) + tuple(arm)}
    cases = {
        "straw": (Pose2D(float(head[0]), float(head[1]), seat_yaw), None),
        "forearm": (
            Pose2D(float(forearm[0]), float(forearm[1]), seat_yaw),
            [forearm + np.array([0, 0, CLEARANCE_M]), forearm + np.array([0, 0, LIFT_M - PRESS_M])],
        ),
    }
    rows = []
    print(
        f"{'case':8s} {'side':6s} {'d [m]':>6s} {'body':>5s} "
        + " ".join(f"{c + ' clear/any [mm]':>24s}" for c in chains)
    )
    for case, (target_pose, points) in cases.items():
        if case not in args.cases:
            continue
        for side in args.sides:
            for dist in args.distances:
                m_star = desired_pose(
                    target_pose, TargetedParams(side=side, desired_distance_m=dist, comfort_radius_m=dist)
                )  # type: ignore[arg-type]
                sim.data.qpos[:] = home
                _place_robot(sim, sim.data, m_star)
                body_clear = _body_clear(sim, sim.data.qpos)
                if points is None:  # the straw offset is given in M: turn it with the robot
                    c, s_ = math.cos(m_star.theta), math.sin(m_star.theta)
                    off = np.asarray(args.straw, float)
                    points_here = [mouth - np.array([c * off[0] - s_ * off[1], s_ * off[0] + c * off[1], off[2]])]
                else:
                    points_here = points
                row: dict[str, object] = {"case": case, "side": side, "distance_m": dist, "body_clear": body_clear}
                cells = []
                for chain_name, joints in chains.items():
                    clear_err, any_err = (
                        _solve(sim, joints, points_here, args.starts) if body_clear else (math.inf, math.nan)
                    )
                    reached = body_clear and clear_err <= 0.02
                    row[chain_name] = {"error_clear_m": clear_err, "error_any_m": any_err, "reached": reached}
                    cells.append(f"{clear_err * 1000:8.0f} / {any_err * 1000:5.0f} {'ok' if reached else '--':>3s}")
                rows.append(row)
                print(
                    f"{case:8s} {side:6s} {dist:6.2f} {'yes' if body_clear else 'no':>5s} "
                    + " ".join(f"{c:>24s}" for c in cells)
                )
    summary = {}
    for case in cases:
        for chain_name in chains:
            ok = [r["distance_m"] for r in rows if r["case"] == case and r[chain_name]["reached"]]  # type: ignore[index]
            clear = [r["distance_m"] for r in rows if r["case"] == case and r["body_clear"]]
            summary[f"{case}/{chain_name}"] = {
                "reached_at_m": ok,
                "max_distance_m": max(ok) if ok else None,
                "body_clear_at_m": clear,
            }
            print(f"{case}/{chain_name}: reached (≤ 2 cm, no contact) at d = {ok or 'none'}")
    sim.data.qpos[:] = home
    out = {
        "mouth_m": mouth.tolist(), "head_m": head.tolist(), "forearm_m": forearm.tolist(),
        "shoulder_height_m": float(shoulder[2]), "rows": rows, "summary": summary,
        "mouth_above_shoulder_m": float(mouth[2] - shoulder[2]),
        "straw_tip_from_grip_m": list(args.straw),
        "horizontal_head_to_mouth_m": float(math.hypot(*(mouth - head)[:2])),
    }  # fmt: skip
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(out, indent=2))
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
