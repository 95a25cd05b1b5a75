"""The four controllers closed around the simulator (in one process, commands acting from the next
step as in lockstep): the *joints* follow the plans, the lead beats plain commanding, and the eyes
hold each fixation while the head turns."""

from __future__ import annotations

import numpy as np
import pytest
from limb_fixtures import kinematics, planner
from limb_sim_loop import LoopRecord, run_goal

from services.limbs.vor import eye_angles_towards, gaze_direction
from services.motion.actions import Action
from sim.joints import EYE_LIMITS, LIMB_JOINTS

LEAD_IN_S = 0.5


def _tracking_rms_deg(record: LoopRecord, reference: np.ndarray, limb: str) -> float:
    i0 = int(np.argmax(record.time_ns >= round(LEAD_IN_S * 1e9)))
    measured = np.column_stack([record.positions[j][i0 : i0 + len(reference)] for j in LIMB_JOINTS[limb]])  # type: ignore[index]
    return float(np.degrees(np.sqrt(np.mean((measured - reference) ** 2))))


@pytest.mark.parametrize("style", ["human_like", "minimum_jerk"])
def test_joints_follow_the_plan(style: str) -> None:
    p = planner()
    record = run_goal(p, "give", "right", style, lead_in_s=LEAD_IN_S)
    plan = p.plan(Action("give", "right"), style)
    rms = {limb: _tracking_rms_deg(record, plan.joints_rad[limb], limb) for limb in ("head", "torso", "right_arm")}
    # the arm: 0.4° until the object's start moved nearer the body (the layout's reach study); the
    # longer reach now leaves 0.52° / 0.76° (human-like / baseline), most of it in the first 0.2 s
    arm_bound = 0.6 if style == "human_like" else 0.85
    assert (
        rms["torso"] < 0.2 and rms["right_arm"] < arm_bound and rms["head"] < (0.8 if style == "human_like" else 2.0)
    ), rms
    finals = [u.state for _, u in record.statuses if u.state in ("succeeded", "failed", "cancelled")]
    assert finals == ["succeeded"] * 4


def test_the_lead_beats_commanding_the_reference() -> None:
    p = planner()
    plan = p.plan(Action("give", "right"), "human_like")
    with_lead = run_goal(p, "give", "right", "human_like", lead_in_s=LEAD_IN_S)
    without = run_goal(p, "give", "right", "human_like", lead_in_s=LEAD_IN_S, delay_s=0.0, lag_compensation=False)
    for limb in ("head", "torso", "right_arm"):
        led, plain = (_tracking_rms_deg(r, plan.joints_rad[limb], limb) for r in (with_lead, without))
        assert led < 0.6 * plain, (limb, led, plain)


def test_the_eyes_hold_each_fixation_while_the_head_turns() -> None:
    p = planner()
    action = Action("give", "left")
    record = run_goal(p, action.kind, action.side, "human_like", lead_in_s=LEAD_IN_S)
    plan = p.plan(action, "human_like")
    kin = kinematics()
    i0 = int(np.argmax(record.time_ns >= round(LEAD_IN_S * 1e9)))
    errors, head_speed = [], []
    for f in plan.fixations:
        # the steady part of each fixation: after the saccade has landed, until the next starts
        for i in range(round((f.start_s + 0.15) / 0.005), round(f.end_s / 0.005)):
            row = {n: record.positions[n][i0 + i] for n in LIMB_JOINTS["torso"] + LIMB_JOINTS["head"]}
            kin.set_joints(row | {n: 0.0 for n in LIMB_JOINTS["eyes"]})
            origin, rotation = kin.eyes_frame_chest()
            eyes = np.array([record.positions[n][i0 + i] for n in LIMB_JOINTS["eyes"]])
            wanted = eye_angles_towards(plan.gaze_points_m[i], origin, rotation)
            if not all(
                EYE_LIMITS[n][0] < a < EYE_LIMITS[n][1] for n, a in zip(LIMB_JOINTS["eyes"], wanted, strict=True)
            ):
                continue  # beyond the eyes' range (the object in the hand, low with the head level)
            target = plan.gaze_points_m[i] - origin
            cos = gaze_direction(eyes, rotation) @ target / np.linalg.norm(target)
            errors.append(np.degrees(np.arccos(np.clip(cos, -1, 1))))
            head_speed.append(
                abs(record.positions["neck_yaw"][i0 + i + 1] - record.positions["neck_yaw"][i0 + i]) / 0.005
            )
    kin.reset()
    errors_deg, speed = np.array(errors), np.array(head_speed)
    assert len(errors_deg) > 50
    assert np.degrees(speed.max()) > 20, (
        "the head should be turning during some fixation for this test to mean anything"
    )
    assert np.median(errors_deg) < 0.5 and np.percentile(errors_deg, 95) < 2.0, (
        np.median(errors_deg),
        errors_deg.max(),
    )
