"""Beyond the paper in the placing-giving experiment: partners seated between the demonstrated ones.

Human-like goals at seat bearings half-way between S1 and S2 (+37.5°) and between S2 and S3
(−37.5°), for giving and placing, run through the task-conditioned model
(:class:`~services.motion.task_conditioned.TaskConditionedModel`, ``surrogate limb --conditioned``).
Scored from the recording: the final wrist against the target for that seat
(:func:`~services.motion.scene_geometry.robot_targets`) [m], and whether the head's and the torso's
yaw peak (largest |yaw| from onset, recorded joints) lies between those of the two neighbouring
demonstrated actions, recorded in the same run.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from services.limbs.kinematics import RobotKinematics
from services.motion import quaternions as Q
from services.motion.actions import Action
from services.motion.icub_joint_map import head_orientation, torso_orientation
from services.motion.scene_geometry import robot_targets
from sim.joints import LIMB_JOINTS

SEATS: tuple[tuple[Action, float, tuple[str, str]], ...] = (
    (Action("give", "left"), float(np.deg2rad(37.5)), ("left", "centre")),
    (Action("give", "right"), float(np.deg2rad(-37.5)), ("centre", "right")),
    (Action("place", "left"), float(np.deg2rad(37.5)), ("left", "centre")),
    (Action("place", "right"), float(np.deg2rad(-37.5)), ("centre", "right")),
)
"""(action sent, seat bearing [rad], the neighbouring demonstrated sides)."""


def goal_id(action: Action, bearing_rad: float) -> str:
    return f"generalisation-{action.kind}-{np.rad2deg(bearing_rad):+.1f}deg"


def yaw_peaks_deg(joints: dict[str, np.ndarray]) -> dict[str, float]:
    """Signed yaw [deg] of largest magnitude of the head (in the torso) and the torso (in the base)."""
    out = {}
    for part, limb, to_q in (("head", "head", head_orientation), ("torso", "torso", torso_orientation)):
        yaw = Q.to_euler_ypr(to_q(np.column_stack([joints[j] for j in LIMB_JOINTS[limb]])))[:, 0]  # type: ignore[index]
        out[part] = float(np.rad2deg(yaw[int(np.argmax(np.abs(yaw)))]))
    return out


def score(movements: list[Any], kinematics: RobotKinematics) -> dict[str, Any]:
    """Per generalisation goal: final wrist error [m] and the yaw peaks against the neighbours'."""
    from services.experiments.placing_giving_scores import wrist_path

    by_id = {m.goal_id: m for m in movements}
    rows: dict[str, Any] = {}
    for action, bearing, sides in SEATS:
        m = by_id.get(goal_id(action, bearing))
        neighbours = [by_id.get(f"human_like-{action.kind}_{side}") for side in sides]
        if m is None or any(n is None for n in neighbours):
            continue
        if len(m.joints[LIMB_JOINTS["head"][0]]) < 2:  # refused, or the recording ended before it
            rows[goal_id(action, bearing)] = {"missing": True}
            continue
        wrist = wrist_path(kinematics, m)
        target = robot_targets(action, seat_bearing_rad=bearing).wrist_goal_m
        peaks = yaw_peaks_deg(m.joints)
        around = [yaw_peaks_deg(n.joints) for n in neighbours]  # type: ignore[union-attr]
        between = {
            part: bool(min(a[part] for a in around) - 0.5 <= peaks[part] <= max(a[part] for a in around) + 0.5)
            for part in ("head", "torso")
        }
        rows[goal_id(action, bearing)] = {
            "final_wrist_error_m": float(np.linalg.norm(wrist[-1] - target)),
            "yaw_peak_deg": peaks,
            "neighbour_yaw_peaks_deg": dict(zip(sides, around, strict=True)),
            "yaw_peak_between_neighbours": between,
        }
    done = [r for r in rows.values() if not r.get("missing")]
    errors = [r["final_wrist_error_m"] for r in done]
    return {
        "final_wrist_error_m": max(errors) if errors and len(done) == len(rows) else None,
        "yaw_peaks_between_neighbours": all(all(r["yaw_peak_between_neighbours"].values()) for r in done)
        if done
        else None,
        "per_goal": rows,
    }
