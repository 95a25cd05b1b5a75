"""Online BCI figures from attention (ground truth) and intents, on constructed sessions."""

from __future__ import annotations

import pytest

from services.experiments.bci_online_config import config_from
from services.experiments.bci_online_metrics import AttentionEvent, IntentEvent, gaze_segments, online_figures


def attention_trace(
    segments: list[tuple[float, float, str]], end_s: float, rate_hz: float = 10.0
) -> list[AttentionEvent]:
    """Messages at ``rate_hz`` plus one at every change; ``segments`` are (arrival, leave, stimulus)."""
    times = sorted(
        {round(k / rate_hz, 6) for k in range(int(end_s * rate_hz) + 1)} | {t for s in segments for t in s[:2]}
    )

    def at(t: float) -> str:
        return next((sid for a, b, sid in segments if a <= t < b), "")

    return [AttentionEvent(t, at(t)) for t in times]


def test_segments_start_at_gaze_arrival_and_end_when_the_gaze_moves() -> None:
    trace = attention_trace([(1.23, 4.0, "left"), (4.0, 6.5, "stop"), (8.0, 9.0, "left")], 10.0)
    assert [(s.stimulus_id, s.arrival_s, s.end_s) for s in gaze_segments(trace, 10.0)] == [
        ("left", 1.23, 4.0),
        ("stop", 4.0, 6.5),
        ("left", 8.0, 9.0),
    ]


def test_figures_of_a_constructed_session() -> None:
    # 4 commands over 120 s: recognised after 1.5 s, after 3.0 s (too late), wrong then right, never
    segs = [(10.0, 12.0, "left"), (30.0, 33.5, "right"), (50.0, 53.0, "stop"), (70.0, 76.0, "forward")]
    intents = [
        IntentEvent(11.5, "left"),
        IntentEvent(33.0, "right"),
        IntentEvent(51.0, "left"),
        IntentEvent(52.4, "stop"),
        IntentEvent(12.5, "left"),  # 0.5 s after the gaze left: late, still this command (a repeat)
        IntentEvent(20.0, "stop"),  # in rest: a false activation
        IntentEvent(100.0, "right"),  # in rest
    ]
    f = online_figures(attention_trace(segs, 120.0), intents, 0.0, 120.0, within_s=2.5, late_grace_s=1.0)
    assert f["n_commands"] == 4 and f["n_recognised"] == 3 and f["n_recognised_within"] == 2
    assert f["recognised_within_2_5s"] == pytest.approx(0.5)
    assert f["median_delay_s"] == pytest.approx(2.4)  # delays 1.5, 3.0, 2.4
    assert f["n_wrong"] == 1 and f["n_intents_during_commands"] == 5
    assert f["wrong_command_rate"] == pytest.approx(1 / 5)
    assert f["n_repeats"] == 1
    rest_s = 120.0 - sum(b - a + 1.0 for a, b, _ in segs)
    assert f["rest_minutes"] == pytest.approx(rest_s / 60)
    assert f["n_false_activations"] == 2
    assert f["false_activations_per_min"] == pytest.approx(2 / (rest_s / 60))


def test_grace_does_not_steal_intents_from_the_next_command_or_double_count_rest() -> None:
    segs = [(10.0, 12.0, "left"), (12.5, 14.0, "right")]
    f = online_figures(attention_trace(segs, 30.0), [IntentEvent(12.7, "right")], 0.0, 30.0, late_grace_s=1.0)
    assert f["n_recognised"] == 1 and f["n_wrong"] == 0
    assert f["rest_minutes"] == pytest.approx((30.0 - (15.0 - 10.0)) / 60)


def test_an_idle_session_has_no_commands_and_counts_every_intent_as_false() -> None:
    f = online_figures(attention_trace([], 60.0), [IntentEvent(5.0, "left")], 0.0, 60.0)
    assert f["n_commands"] == 0 and f["recognised_within_2_5s"] == 0.0
    assert f["false_activations_per_min"] == pytest.approx(1.0)
    with pytest.raises(ValueError, match="ends"):
        online_figures([], [], 5.0, 5.0)


def test_config_from_namespace_mapping_and_prefixes() -> None:
    import argparse

    ns = argparse.Namespace(
        seed=[1, 2, 3], online_seed=7, rtf=2.0, eeg_args="--preset weak", json="x.json", rescore=None
    )
    cfg = config_from(ns)
    assert cfg.seed == 7 and cfg.rtf == 2.0 and cfg.eeg_args == ("--preset", "weak") and cfg.rescore == ""
    assert cfg.lockstep, "experiments run in lockstep unless told otherwise"
    assert config_from({"scenario": "compose/scenarios/bci_can.yaml"}).scenario.endswith("bci_can.yaml")
