"""The figures of one drink or raise-arm run, from its recording (ground truth against what happened).

- ``outcome``: the planner's last state (``done`` is a success) and its ``reason``; a run that never
  reached ``done`` or ``failed`` is ``timeout``; ``stage``: the last state it entered;
- ``min_distance_m``: the least distance from the robot base to Γ's centre (the task's body part,
  ground truth, on the floor) while navigating (directional and targeted), against
  ``comfort_radius_m``;
- ``final_position_error_m``, ``final_heading_error_deg``: the base at the end of targeted navigation
  against M* computed from the true body part (the user faces the seat's yaw);
- drink ``mouth_error_m``: the can's centre at the end of giving against the mouth target (the true
  mouth plus the straw offset); raise-arm ``lift_m``: the forearm's highest rise while held, and
  ``held_s``: how long it stayed ≥ 10 cm up;
- ``selections``: every BCI command (gaze arrival → intent, latency), ``phases``: each state's
  sim-time duration.
"""

from __future__ import annotations

import math
from dataclasses import replace
from itertools import pairwise
from pathlib import Path
from typing import Any

import numpy as np

from schemas.bci import Attention, Intent
from schemas.foxglove import PoseInFrame
from schemas.planner import PlannerState
from schemas.registry import topic
from services.experiments.assist_stack import AssistOptions, RunSeeds
from services.experiments.harness import read_recording
from services.planner.arm_sequences import ArmParams
from services.planner.geometry import Pose2D
from services.planner.targeted import desired_pose, params_for

TRUTH_TOPIC = topic("truth/{entity}").name
NAVIGATING = ("directional_navigation", "targeted_navigation", "halted", "body_parts")
TARGET_ENTITY = {"drink": "user_head", "raise-arm": "forearm"}
"""The ground-truth entity of each task's body part (M* is placed from it)."""
TARGET_OF_TASK = {"drink": "user_head", "raise-arm": "user_forearm"}
COMFORT_CENTRE_ENTITY = "user_head"
"""Γ is centred on the user's head in both tasks (``services.planner.targeted.TARGET_PARAMS``)."""
LIFT_TARGET_M = 0.10


def _yaw(q: Any) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def read_run(recording: Path) -> dict[str, Any]:
    """Time series of the recording: truth per entity ``(t, x, y, z, yaw)``, states, attention, intents."""
    truth: dict[str, list[tuple[float, ...]]] = {}
    states: list[tuple[float, PlannerState]] = []
    attention: list[tuple[float, Attention]] = []
    intents: list[tuple[float, Intent]] = []
    for r in read_recording(recording, types=(PoseInFrame, PlannerState, Attention, Intent)):
        m = r.message
        if isinstance(m, PoseInFrame) and r.topic == TRUTH_TOPIC:
            p = m.pose.position
            t = m.header.stamp_ns * 1e-9
            truth.setdefault(str(r.param), []).append((t, p.x, p.y, p.z, _yaw(m.pose.orientation)))
        elif isinstance(m, PlannerState):
            states.append((m.header.stamp_ns * 1e-9, m))
        elif isinstance(m, Attention):
            attention.append((m.header.stamp_ns * 1e-9, m))
        elif isinstance(m, Intent):
            intents.append((m.header.stamp_ns * 1e-9, m))
    arrays = {k: np.array(sorted(v)) for k, v in truth.items()}
    return {"truth": arrays, "states": states, "attention": attention, "intents": intents}


def state_spans(states: list[tuple[float, PlannerState]], end_s: float) -> list[tuple[str, float, float]]:
    """``(state, start, end)`` of each stretch the planner spent in one state [s of sim time]."""
    spans: list[tuple[str, float, float]] = []
    for t, s in states:
        if spans and spans[-1][0] == s.state:
            continue
        if spans:
            spans[-1] = (spans[-1][0], spans[-1][1], t)
        spans.append((s.state, t, end_s))
    return spans


def selections(attention: list[tuple[float, Attention]], intents: list[tuple[float, Intent]]) -> list[dict[str, Any]]:
    """Each gaze the user fixed on a stimulus, and the first intent for it after the gaze arrived."""
    out: list[dict[str, Any]] = []
    current = ""
    for t, a in attention:
        if a.stimulus_id and a.stimulus_id != current:
            out.append({"stimulus": a.stimulus_id, "gaze_s": round(t, 3), "intent_s": None, "latency_s": None,
                        "intention": a.intention})  # fmt: skip
        current = a.stimulus_id
    for row in out:
        later = [t for t, i in intents if i.stimulus_id == row["stimulus"] and t >= row["gaze_s"]]
        if later and later[0] - row["gaze_s"] < 15.0:
            row["intent_s"] = round(later[0], 3)
            row["latency_s"] = round(later[0] - row["gaze_s"], 3)
    return out


def _at(series: np.ndarray, t: float) -> np.ndarray:
    i = int(np.clip(np.searchsorted(series[:, 0], t), 0, len(series) - 1))
    return series[i]


def score_run(recording: Path, run: RunSeeds, opts: AssistOptions) -> dict[str, Any]:
    data = read_run(recording)
    truth, states = data["truth"], data["states"]
    base = truth.get("base")
    end_s = float(base[-1, 0]) if base is not None and len(base) else 0.0
    spans = state_spans(states, end_s)
    last = states[-1][1] if states else None
    outcome = last.state if last is not None and last.state in ("done", "failed") else "timeout"
    reason = (last.reason if last is not None and last.state == "failed" else "") or (
        "" if outcome == "done" else f"timeout in state {last.state if last else 'none'}"
    )
    base_params = params_for(TARGET_OF_TASK[opts.experiment])
    params = replace(
        base_params,
        comfort_radius_m=opts.comfort_radius_m or base_params.comfort_radius_m,
        desired_distance_m=opts.desired_distance_m or base_params.desired_distance_m,
    )
    target_name = TARGET_ENTITY[opts.experiment]
    figures: dict[str, Any] = {
        "seed": run.seed,
        "subject_seed": run.subject_seed,
        "user_seat": [run.user_seat.x, run.user_seat.y, run.user_seat.yaw],
        "robot_start": [run.robot_start.x, run.robot_start.y, run.robot_start.yaw],
        "outcome": outcome,
        "reason": reason,
        "stage": spans[-1][0] if spans else "none",
        "sim_s": round(end_s, 2),
        "comfort_radius_m": params.comfort_radius_m,
        "desired_distance_m": params.desired_distance_m,
        "phases": [{"state": s, "start_s": round(a, 2), "duration_s": round(b - a, 2)} for s, a, b in spans],
        "selections": selections(data["attention"], data["intents"]),
    }
    target, head = truth.get(target_name), truth.get(COMFORT_CENTRE_ENTITY)
    if base is not None and target is not None and head is not None and len(target) and len(head):
        centre, body_part = head[-1], target[-1]
        nav = [(a, b) for s, a, b in spans if s in NAVIGATING]
        mask = np.zeros(len(base), bool)
        for a, b in nav:
            mask |= (base[:, 0] >= a) & (base[:, 0] <= b)
        distance = np.hypot(base[:, 1] - centre[1], base[:, 2] - centre[2])
        figures["min_distance_m"] = round(float(distance[mask].min()), 4) if mask.any() else None
        figures["distance_series"] = [
            [round(float(t), 2), round(float(d), 4)] for t, d in zip(base[::25, 0], distance[::25], strict=True)
        ]
        figures["path"] = [[round(float(x), 4), round(float(y), 4)] for x, y in base[::10, 1:3]]
        goal = desired_pose(Pose2D(float(body_part[1]), float(body_part[2]), run.user_seat.yaw), params)
        figures["m_star"] = [goal.x, goal.y, goal.theta]
        figures["target_xy"] = [float(centre[1]), float(centre[2])]
        arrived = next(  # the end of a targeted navigation that arrived (the interaction followed)
            (b for (s, _, b), (after, _, _) in pairwise(spans)
             if s == "targeted_navigation" and after in ("touching", "giving")),
            None,
        )  # fmt: skip
        if arrived is not None:
            at = _at(base, arrived)
            figures["final_position_error_m"] = round(math.hypot(at[1] - goal.x, at[2] - goal.y), 4)
            figures["final_heading_error_deg"] = round(
                abs(math.degrees(math.remainder(at[4] - goal.theta, 2 * math.pi))), 3
            )
    if opts.experiment == "drink":
        _score_mouth(truth, spans, figures)
    else:
        _score_lift(truth, spans, figures)
    return figures


def _score_mouth(truth: dict[str, np.ndarray], spans: list[tuple[str, float, float]], figures: dict[str, Any]) -> None:
    giving = next(((a, b) for s, a, b in spans if s == "giving"), None)
    can, mouth = truth.get("can"), truth.get("mouth")
    if giving is None or can is None or mouth is None:
        return
    target = _at(mouth, giving[1])[1:4] + np.asarray(ArmParams().straw_offset_m)
    figures["mouth_error_m"] = round(float(np.linalg.norm(_at(can, giving[1])[1:4] - target)), 4)


def _score_lift(truth: dict[str, np.ndarray], spans: list[tuple[str, float, float]], figures: dict[str, Any]) -> None:
    forearm = truth.get("forearm")
    held = [(a, b) for s, a, b in spans if s in ("lifting", "holding", "lowering")]
    if forearm is None or not held:
        return
    rest_z = float(forearm[0, 3])
    a, b = held[0][0], held[-1][1]
    window = forearm[(forearm[:, 0] >= a) & (forearm[:, 0] <= b)]
    if not len(window):
        return
    rise = window[:, 3] - rest_z
    figures["lift_m"] = round(float(rise.max()), 4)
    up = window[rise >= LIFT_TARGET_M, 0]
    figures["held_s"] = round(float(up[-1] - up[0]), 2) if len(up) else 0.0
