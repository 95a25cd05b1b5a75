"""The closed-loop harness: the scripted user, the synthesizer and the online decoder in one process."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest
from ssvep_sessions import short_scenario

from services.experiments.bci_closed_loop import ClosedLoopConfig, pooled, run_subject
from services.experiments.bci_online_scoring import pooled_sessions
from services.experiments.seeds import parse_seeds


def test_a_good_user_commands_every_stimulus_in_the_closed_loop(tmp_path: Path) -> None:
    scenario = short_scenario(tmp_path / "short.yaml", ["go: forward", "go: left", "go: right", "select: stop"])
    cfg = replace(ClosedLoopConfig(), scenario=scenario, preset="good")
    figures = run_subject(4, cfg)
    assert figures["n_commands"] == 4
    assert figures["n_recognised"] == 4
    assert figures["n_wrong"] == 0
    assert figures["recognised_within_2_5s"] >= 0.75
    total = pooled([figures, figures])
    assert total["n_commands"] == 8 and total["recognised_within_2_5s"] == figures["recognised_within_2_5s"]


def test_seed_ranges() -> None:
    assert parse_seeds("0-3,10") == [0, 1, 2, 3, 10]
    assert parse_seeds("1000") == [1000]
    with pytest.raises(ValueError, match="'x' is not a seed"):
        parse_seeds("1000,x")
    with pytest.raises(ValueError, match="'5-2'"):
        parse_seeds("5-2")


def test_stack_sessions_pool_over_commands_and_rest() -> None:
    def session(seed: int, within: int, fa: int, rest_min: float, delays: list[float | None]) -> dict[str, Any]:
        return {
            "seed": seed,
            "decoder": "etrca+fbcca",
            "n_commands": len(delays),
            "n_recognised": sum(d is not None for d in delays),
            "n_recognised_within": within,
            "n_wrong": 0,
            "n_intents_during_commands": sum(d is not None for d in delays),
            "n_false_activations": fa,
            "n_repeats": 0,
            "rest_minutes": rest_min,
            "commands": [{"delay_s": d} for d in delays],
        }

    total = pooled_sessions([session(1, 2, 1, 3.0, [1.0, 2.0, None, 3.0]), session(2, 1, 0, 1.0, [1.5, None])])
    assert total["recognised_within_2_5s"] == pytest.approx(3 / 6)
    assert total["false_activations_per_min"] == pytest.approx(1 / 4.0)  # pooled, not a mean of 0.33 and 0
    assert total["median_delay_s"] == pytest.approx(1.75)
    assert total["seeds"] == [1, 2] and len(total["sessions"]) == 2
