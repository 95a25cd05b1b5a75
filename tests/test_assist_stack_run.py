"""One short raise-arm run of the whole stack (every service its own process, lockstep, recorded):
the planner starts directional navigation, the ui offers its stimuli, walking commands the base,
and the experiment writes its figures with the issue's keys."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from schemas.bci import StimulusSet
from schemas.planner import PlannerState
from schemas.robot import BaseVelocity
from services.experiments.assist_run import main
from services.experiments.harness import read_recording


@pytest.mark.slow
def test_a_short_raise_arm_run_wires_planner_ui_and_walking(tmp_path: Path) -> None:
    out = tmp_path / "ra"
    code = main("raise-arm", ["--runs", "1", "--sim-timeout-s", "2", "--detectors", "marker", "--out", str(out)])
    assert code == 1  # a 2 s run cannot meet the targets: the verdicts say so
    report = json.loads((out / "raise_arm.json").read_text())
    for key in ("runs", "successes", "min_distance_m", "comfort_radius_m", "final_position_error_m",
                "final_heading_error_deg", "failures", "per_run", "lift_m"):  # fmt: skip
        assert key in report, key
    assert report["runs"] == 1 and report["successes"] == 0
    assert report["failures"][0]["seed"] == 0 and "timeout" in report["failures"][0]["reason"]
    recording = Path(report["per_run"][0]["recording"])
    states, offers, commands = [], [], []
    for r in read_recording(recording, types=(PlannerState, StimulusSet, BaseVelocity)):
        m = r.message
        if isinstance(m, PlannerState):
            states.append(m)
        elif isinstance(m, StimulusSet):
            offers.append([s.id for s in m.stimuli])
        elif r.topic == "cmd/base_velocity":
            commands.append(m)
    assert states and states[0].state == "directional_navigation" and states[0].display == "directions"
    assert ["forward", "left", "right", "stop"] in offers
    assert commands and all(c.linear_mps == 0 and c.angular_radps == 0 for c in commands)  # nobody selected yet
    assert (out / "raise_arm_report.png").stat().st_size > 10_000
