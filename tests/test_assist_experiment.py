"""The drink and raise-arm experiments' seeds, stack and figures (the runs themselves: slow tests)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from schemas.base import Header
from schemas.bci import Attention, Intent
from schemas.planner import PlannerState
from services.experiments.assist_run import aggregate, verdicts
from services.experiments.assist_scores import selections, state_spans
from services.experiments.assist_stack import PARTICIPANTS, AssistOptions, run_spec, seeds_of
from sim import layout as L


def test_seeds_vary_seat_start_and_subject_and_repeat() -> None:
    opts = AssistOptions("drink", Path("/tmp"))
    a, b = seeds_of(3, opts), seeds_of(4, opts)
    assert a == seeds_of(3, opts) and a != b and a.subject_seed == 3
    assert abs(a.user_seat.x - L.USER_SEAT.x) <= opts.seat_jitter_m
    assert abs(math.degrees(a.robot_start.yaw - L.DESK_STANCE.yaw)) <= opts.start_jitter_deg


def test_every_service_is_its_own_process_and_the_sim_waits_for_each() -> None:
    spec = run_spec(seeds_of(0, AssistOptions("raise-arm", Path("/tmp"))), AssistOptions("raise-arm", Path("/tmp")))
    assert set(PARTICIPANTS) <= set(spec.services) and spec.lockstep
    sim = spec.services["sim"].command
    assert sim[sim.index("--lockstep-wait-for") + 1].split(",") == list(PARTICIPANTS)
    assert "--goal" in spec.services["user"].command and "--planner" in spec.services["ui"].command


def state(t: float, name: str, reason: str = "") -> tuple[float, PlannerState]:
    return t, PlannerState(header=Header(stamp_ns=round(t * 1e9)), state=name, reason=reason)


def test_phases_and_selections_from_what_was_recorded() -> None:
    spans = state_spans([state(0, "a"), state(1, "a"), state(2, "b"), state(5, "c")], 9.0)
    assert spans == [("a", 0, 2), ("b", 2, 5), ("c", 5, 9.0)]
    att = [(t, Attention(header=Header(stamp_ns=round(t * 1e9)), set_id=1, stimulus_id=s)) for t, s in
           ((1.0, ""), (2.0, "left"), (3.0, "left"), (6.0, ""), (7.0, "stop"))]  # fmt: skip
    intents = [(4.5, Intent(header=Header(stamp_ns=0), set_id=1, stimulus_id="left", frequency_hz=8.0,
                             kind="direction", target="left", confidence=1.0))]  # fmt: skip
    rows = selections(att, intents)
    assert [(r["stimulus"], r["latency_s"]) for r in rows] == [("left", 2.5), ("stop", None)]


def test_top_level_figures_are_the_worst_over_runs_and_failures_name_seed_and_reason() -> None:
    runs = [
        {"seed": 0, "outcome": "done", "reason": "", "comfort_radius_m": 0.45, "min_distance_m": 0.46,
         "final_position_error_m": 0.01, "final_heading_error_deg": 0.5, "mouth_error_m": 0.015},
        {"seed": 1, "outcome": "failed", "reason": "out_of_reach", "comfort_radius_m": 0.45, "min_distance_m": 0.44,
         "final_position_error_m": 0.03, "final_heading_error_deg": 0.2},
    ]  # fmt: skip
    report = aggregate("drink", runs)
    assert report["runs"] == 2 and report["successes"] == 1
    assert report["min_distance_m"] == 0.44 and report["final_position_error_m"] == 0.03
    assert report["final_heading_error_deg"] == 0.5 and report["mouth_error_m"] == 0.015
    assert report["failures"] == [{"seed": 1, "reason": "out_of_reach"}] and "lift_m" not in report
    rows = {t: ok for t, ok, _ in verdicts(report)}
    assert not rows["successes >= 19 of 20 (95 %)"] and rows["never inside Γ: min distance >= R - 2 cm"]
    assert not rows["final position error <= 2 cm"]


@pytest.mark.parametrize("experiment", ["drink", "raise-arm"])
def test_the_cli_refuses_a_bad_seed_list(experiment: str, capsys: pytest.CaptureFixture[str]) -> None:
    from services.experiments.assist_run import main

    assert main(experiment, ["--seeds", "3-1"]) == 2
    assert "3-1" in capsys.readouterr().err
