"""An online BCI session's figures: scored from its recording (``user/attention``, the ground
truth, against ``bci/intent``, what the decoder said), pooled over several sessions, and as a
readable table with the issue's targets (the counting itself:
:mod:`services.experiments.bci_online_metrics`)."""

from __future__ import annotations

import statistics
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from schemas.bci import Attention, Intent, SsvepScores
from schemas.robot import Clock
from services.experiments.bci_online_config import OnlineConfig
from services.experiments.bci_online_metrics import AttentionEvent, IntentEvent, figures_of, score_session
from services.experiments.harness import read_recording


def pooled_sessions(sessions: list[dict[str, Any]]) -> dict[str, Any]:
    """Figures of several sessions pooled over their commands and rest, with each session's own."""
    n = sum(s["n_commands"] for s in sessions)
    during = sum(s["n_intents_during_commands"] for s in sessions)
    rest_min = sum(s["rest_minutes"] for s in sessions)
    delays = sorted(c["delay_s"] for s in sessions for c in s["commands"] if c["delay_s"] is not None)
    counts = ("n_commands", "n_recognised", "n_recognised_within", "n_wrong", "n_intents_during_commands")
    figures: dict[str, Any] = {k: sum(s[k] for s in sessions) for k in (*counts, "n_false_activations", "n_repeats")}
    figures.update(
        recognised_within_2_5s=figures["n_recognised_within"] / n if n else 0.0,
        false_activations_per_min=figures["n_false_activations"] / rest_min if rest_min else 0.0,
        wrong_command_rate=figures["n_wrong"] / during if during else 0.0,
        recognised_fraction=figures["n_recognised"] / n if n else 0.0,
        median_delay_s=statistics.median(delays) if delays else None,
        rest_minutes=rest_min,
        seeds=[s["seed"] for s in sessions],
        decoder=sessions[0]["decoder"] if sessions else "",
        sessions=sessions,
    )
    return figures


def score_recording(cfg: OnlineConfig, recording: Path) -> dict[str, Any]:
    """The session's figures from its recording: ``user/attention`` against ``bci/intent``."""
    attention: list[AttentionEvent] = []
    intents: list[IntentEvent] = []
    scores = 0
    last_s = 0.0
    for item in read_recording(recording, types=(Attention, Intent, SsvepScores, Clock)):
        stamp_s = item.message.header.stamp_ns * 1e-9  # type: ignore[attr-defined]
        if isinstance(item.message, Attention):
            attention.append(AttentionEvent(stamp_s, item.message.stimulus_id, item.message.intention))
        elif isinstance(item.message, Intent):
            intents.append(IntentEvent(stamp_s, item.message.stimulus_id))
        elif isinstance(item.message, SsvepScores):
            scores += 1
        else:
            last_s = max(last_s, stamp_s)
    if not attention:
        raise RuntimeError(f"no user/attention in {recording}: did the simulated user run?")
    attention.sort(key=lambda a: a.stamp_s)
    intents.sort(key=lambda i: i.stamp_s)
    end_s = max(last_s, attention[-1].stamp_s)
    start_s = attention[0].stamp_s + cfg.warmup_s
    score = score_session(attention, intents, start_s, end_s, cfg.late_grace_s)
    figures: dict[str, Any] = figures_of(score, end_s - start_s, cfg.within_s, cfg.late_grace_s)
    figures["false_activation_times_s"] = [round(i.stamp_s, 3) for i in score.false_activations]
    commands = [
        {
            "stimulus_id": s.stimulus_id,
            "intention": s.intention,
            "gaze_arrival_s": round(s.arrival_s, 3),
            "gaze_left_s": round(s.end_s, 3),
            "delay_s": None if s.first_correct_delay_s is None else round(s.first_correct_delay_s, 3),
            "intents": [i.stimulus_id for i in s.intents],
        }
        for s in score.segments
    ]
    figures.update(
        {
            "scores_received": scores,
            "rtf": cfg.rtf,
            "lockstep": cfg.lockstep,
            "seed": cfg.seed,
            "decoder": cfg.decoder,
            "scenario": cfg.scenario,
            "recording": str(recording),
            "commands": commands,
        }
    )
    return figures


def format_table(figures: Mapping[str, Any]) -> str:
    """A readable summary of :func:`run_online`'s figures, with the issue's targets."""
    median = figures.get("median_delay_s")
    rows = [
        (
            "recognised within 2.5 s of gaze arrival",
            f"{100 * figures['recognised_within_2_5s']:.1f} %",
            f"{figures['n_recognised_within']}/{figures['n_commands']}",
            ">= 85 %",
        ),
        (
            "false activations per minute of rest",
            f"{figures['false_activations_per_min']:.2f}",
            f"{figures['n_false_activations']} in {figures['rest_minutes']:.1f} min",
            "<= 0.3",
        ),
        (
            "wrong commands",
            f"{100 * figures['wrong_command_rate']:.1f} %",
            f"{figures['n_wrong']}/{figures['n_intents_during_commands']}",
            "<= 1 %",
        ),
        (
            "median delay gaze arrival -> intent",
            "-" if median is None else f"{median:.2f} s",
            f"{figures['n_recognised']} recognised",
            "",
        ),
    ]
    width = max(len(r[0]) for r in rows)
    lines = [f"{'online BCI':<{width}}  {'measured':>9}  {'counts':<22}  target"]
    lines += [f"{a:<{width}}  {b:>9}  {c:<22}  {d}" for a, b, c, d in rows]
    return "\n".join(lines)
