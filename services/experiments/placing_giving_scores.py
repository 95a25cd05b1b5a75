"""Scores of the placing-giving experiment, from the recorded joint states of each goal's movement.

Per goal (one action by one controller), over its movement from the common start time to the end
of the human model's trajectory (no padding; 200 Hz samples of ``sim/joint_states``):

- **Table I**: ``J = Σ_{yaw,pitch,roll} ∫ (d³θ/dt³)² dt`` of the head (in the torso frame, from
  the neck joints) and the torso (in the base frame, from the torso joints), after the fixed
  Savitzky-Golay filter of :mod:`services.motion.jerk`, and ``|1 − J_robot / J_human_model|``;
  beside it ``|ln(J_robot / J_human_model)|``, the RMS angle error against the human model [deg]
  and the log dimensionless jerk of both;
- **wrist path error**: the RMS distance, in normalised coordinates, between the robot's wrist
  (forward kinematics of the recorded torso and arm joints) and the human model's wrist;
- **final wrist error**: the wrist's distance from the action's goal at the end [m];
- **legibility**: an observer trained on human demonstrations
  (:class:`~services.motion.observer.ActionObserver`) names the action from the first 40 % of the
  recorded motion (wrist mapped to the human's workspace, head in the actor frame, and the gaze
  target of the goal's fixation sequence).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from services.limbs.kinematics import RobotKinematics
from services.motion import quaternions as Q
from services.motion.actions import Action
from services.motion.human_model import HumanMotionModel
from services.motion.icub_joint_map import head_orientation, torso_orientation
from services.motion.jerk import jerk_cost, log_dimensionless_jerk, log_jerk_ratio, relative_jerk_error, rms_angle_error
from services.motion.observer import ActionObserver, Observation
from services.motion.scene_geometry import robot_targets
from services.motion.workspace_map import WorkspaceMap
from sim.joints import LIMB_JOINTS

RATE_HZ = 200.0
STYLE_KEYS = {"human_like": "human_like", "minimum_jerk": "baseline"}
"""Goal style → the key the report uses."""


@dataclass(frozen=True)
class Movement:
    """One goal's recorded movement: ``joints`` name → (n,) angles [rad] at 200 Hz from its start."""

    goal_id: str
    action: Action
    style: str
    start_ns: int
    joints: dict[str, np.ndarray]
    fixation_targets: tuple[str, ...]
    """The gaze target at each sample (the goal's fixation sequence)."""
    seat_bearing_rad: float | None = None
    """The goal's seat bearing (beyond the paper), ``None`` for the demonstrated seats."""


def _columns(movement: Movement, limb: str) -> np.ndarray:
    return np.column_stack([movement.joints[j] for j in LIMB_JOINTS[limb]])  # type: ignore[index]


def wrist_path(kinematics: RobotKinematics, movement: Movement) -> np.ndarray:
    """The right wrist (n, 3) [m, chest frame] by forward kinematics of the recorded joints."""
    names = LIMB_JOINTS["torso"] + LIMB_JOINTS["right_arm"]
    out = np.empty((len(movement.joints[names[0]]), 3))
    for i in range(len(out)):
        kinematics.set_joints({n: float(movement.joints[n][i]) for n in names})
        out[i] = kinematics.site_position_chest()
    kinematics.reset()
    return out


def score_movement(model: HumanMotionModel, kinematics: RobotKinematics, movement: Movement) -> dict[str, Any]:
    """The figures of one movement (see the module docstring)."""
    human = model.trajectory(movement.action, RATE_HZ)
    n = min(len(human.time_s), len(movement.joints[LIMB_JOINTS["head"][0]]))
    robot_ypr = {
        "head": Q.to_euler_ypr(head_orientation(_columns(movement, "head")[:n])),
        "torso": Q.to_euler_ypr(torso_orientation(_columns(movement, "torso")[:n])),
    }
    human_ypr = {"head": Q.to_euler_ypr(human.head_xyzw[:n]), "torso": Q.to_euler_ypr(human.torso_xyzw[:n])}
    out: dict[str, Any] = {"samples": n, "complete": n == len(human.time_s)}
    for part in ("head", "torso"):
        j_robot, j_human = jerk_cost(robot_ypr[part], RATE_HZ), jerk_cost(human_ypr[part], RATE_HZ)
        out[part] = {
            "jerk_robot": j_robot,
            "jerk_human_model": j_human,
            "relative_jerk_error": relative_jerk_error(j_robot, j_human),
            "log_jerk_ratio": log_jerk_ratio(j_robot, j_human),
            "rms_angle_error_deg": float(np.degrees(rms_angle_error(robot_ypr[part], human_ypr[part]))),
            "ldlj_robot": log_dimensionless_jerk(robot_ypr[part], RATE_HZ),
            "ldlj_human_model": log_dimensionless_jerk(human_ypr[part], RATE_HZ),
        }
    wrist = wrist_path(kinematics, movement)[:n]
    workspace = WorkspaceMap()
    out["wrist_path_error"] = workspace.path_error(wrist, human.wrist_m[:n])
    out["final_wrist_m"] = wrist[-1].tolist()
    out["final_wrist_error_m"] = float(np.linalg.norm(wrist[-1] - robot_targets(movement.action).wrist_goal_m))
    out["_series"] = {"robot_ypr": robot_ypr, "human_ypr": human_ypr, "wrist": wrist, "human_wrist": human.wrist_m[:n]}
    return out


def observation_of(movement: Movement, wrist_chest_m: np.ndarray) -> Observation:
    """What the observer sees of a robot movement: wrist mapped to the human's scale, head in the actor frame."""
    n = len(wrist_chest_m)
    head_world = Q.multiply(
        torso_orientation(_columns(movement, "torso")[:n]), head_orientation(_columns(movement, "head")[:n])
    )
    t = np.arange(n) / RATE_HZ
    return Observation(
        t,
        WorkspaceMap().robot_to_human(wrist_chest_m),
        Q.to_euler_ypr(head_world)[:, :2],
        movement.fixation_targets[:n],
    )


def legibility(
    observer: ActionObserver, observations: Sequence[tuple[Action, Observation]], fraction: float = 0.4
) -> dict[str, Any]:
    """Accuracy of the observer at ``fraction`` of each movement, and the fraction each needs to settle."""
    right = [observer.predict(obs, fraction * float(obs.time_s[-1])) == truth for truth, obs in observations]
    needed = [observer.earliest_correct_fraction(obs, truth) for truth, obs in observations]
    return {
        "accuracy_at_40pct": float(np.mean(right)) if right else float("nan"),
        "fraction_needed_median": float(np.median(needed)) if needed else float("nan"),
        "fraction_needed": needed,
    }


def aggregate(scores: dict[tuple[str, str], dict[str, Any]]) -> dict[str, Any]:
    """The report's layout: ``table1.{human_like,baseline}.{head,torso}.{placing,giving}`` (mean over
    the three sides), ``rms_angle_error_deg`` (same layout), ``wrist_path_error.{...}`` (the worst
    action) and ``final_wrist_error_m.{...}`` (the worst action), and the per-action figures."""
    kinds = {"place": "placing", "give": "giving"}
    table1: dict[str, Any] = {}
    rms: dict[str, Any] = {}
    log_ratio: dict[str, Any] = {}
    path: dict[str, float] = {}
    final: dict[str, float] = {}
    for style, key in STYLE_KEYS.items():
        mine = {a: s for (a, st), s in scores.items() if st == style}
        if not mine:
            continue
        for table, field in (
            (table1, "relative_jerk_error"),
            (rms, "rms_angle_error_deg"),
            (log_ratio, "log_jerk_ratio"),
        ):
            table[key] = {
                part: {
                    name: float(np.mean([s[part][field] for a, s in mine.items() if a.startswith(kind)]))
                    for kind, name in kinds.items()
                    if any(a.startswith(kind) for a in mine)
                }
                for part in ("head", "torso")
            }
        path[key] = float(max(s["wrist_path_error"] for s in mine.values()))
        final[key] = float(max(s["final_wrist_error_m"] for s in mine.values()))
    between = [
        float(
            np.linalg.norm(
                np.subtract(scores[(a, "human_like")]["final_wrist_m"], scores[(a, "minimum_jerk")]["final_wrist_m"])
            )
        )
        for a, st in scores
        if st == "human_like" and (a, "minimum_jerk") in scores
    ]
    per_action = {
        f"{STYLE_KEYS[st]}/{a}": {k: v for k, v in s.items() if not k.startswith("_")}
        for (a, st), s in sorted(scores.items())
    }
    return {
        "table1": table1,
        "log_jerk_ratio": log_ratio,
        "rms_angle_error_deg": rms,
        "wrist_path_error": path,
        "final_wrist_error_m": final,
        "final_wrist_between_controllers_m": max(between) if between else None,
        "per_action": per_action,
    }


TARGETS = {
    "table1_human_like_max": 0.05,
    "rms_head_deg": 2.0,
    "rms_torso_deg": 1.0,
    "wrist_path_error": 0.05,
    "final_wrist_between_controllers_m": 0.01,
    "legibility_at_40pct": 0.9,
    "generalisation_final_wrist_m": 0.01,
}


def verdicts(report: dict[str, Any]) -> list[dict[str, Any]]:
    """One row per target of issue 10: the figure, the limit, and whether it is met."""
    rows: list[dict[str, Any]] = []
    hl = report["table1"].get("human_like", {})
    for part in ("head", "torso"):
        for kind, value in hl.get(part, {}).items():
            rows.append(
                {
                    "target": f"table1 human_like {part} {kind}",
                    "value": value,
                    "limit": TARGETS["table1_human_like_max"],
                    "op": "<=",
                }
            )
        for kind, value in report["rms_angle_error_deg"].get("human_like", {}).get(part, {}).items():
            rows.append(
                {
                    "target": f"rms angle error human_like {part} {kind} [deg]",
                    "value": value,
                    "limit": TARGETS[f"rms_{part}_deg"],
                    "op": "<=",
                }
            )
    if "human_like" in report["wrist_path_error"]:
        rows.append(
            {
                "target": "wrist path error human_like (worst action)",
                "value": report["wrist_path_error"]["human_like"],
                "limit": TARGETS["wrist_path_error"],
                "op": "<=",
            }
        )
    if report.get("final_wrist_between_controllers_m") is not None:
        rows.append(
            {
                "target": "final wrist, human_like vs baseline [m]",
                "value": report["final_wrist_between_controllers_m"],
                "limit": TARGETS["final_wrist_between_controllers_m"],
                "op": "<=",
            }
        )
    gen = report.get("generalisation", {})
    if gen.get("final_wrist_error_m") is not None:
        rows.append(
            {
                "target": "generalisation: final wrist at the seats between (worst) [m]",
                "value": gen["final_wrist_error_m"],
                "limit": TARGETS["generalisation_final_wrist_m"],
                "op": "<=",
            }
        )
        rows.append(
            {
                "target": "generalisation: yaw peaks between the neighbours'",
                "value": float(gen["yaw_peaks_between_neighbours"]),
                "limit": 1.0,
                "op": ">=",
            }
        )
    if "human_like" in report.get("legibility", {}):
        rows.append(
            {
                "target": "legibility human_like at 40 %",
                "value": report["legibility"]["human_like"],
                "limit": TARGETS["legibility_at_40pct"],
                "op": ">=",
            }
        )
    for row in rows:
        row["pass"] = bool(row["value"] <= row["limit"]) if row["op"] == "<=" else bool(row["value"] >= row["limit"])
    return rows  # fmt: skip
