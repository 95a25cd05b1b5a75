"""The sim loop's per-period timing (``--tick-timing-out``) and the answer window, on the
in-memory bus at real time. Nothing here asserts how long anything took: only the schedule the
loop kept and that the record adds up."""

from __future__ import annotations

import json
import threading
from pathlib import Path

import numpy as np
import pytest

from services.memory_bus import MemoryBus
from services.sim.config import SimConfig
from services.sim.node import SimNode
from services.sim.tick_timing import FIELDS

PERIOD_NS = 5_000_000


def run_sim(tmp_path: Path, **overrides: object) -> dict[str, object]:
    path = tmp_path / "timing.json"
    stats = tmp_path / "stats.json"
    cfg = SimConfig(rtf=1.0, camera=False, duration_s=0.5, tick_timing_out=str(path), stats_out=str(stats), **overrides)  # type: ignore[arg-type]
    node = SimNode(MemoryBus(role="evaluator"), cfg)
    try:
        node.run(threading.Event())
    finally:
        node.close()
    out: dict[str, object] = json.loads(path.read_text())
    out["stats"] = json.loads(stats.read_text())
    return out


def test_every_state_period_is_recorded_with_its_deadline_and_parts(tmp_path: Path) -> None:
    out = run_sim(tmp_path, answer_window=0.0)
    periods = {k: np.array(v) for k, v in out["periods"].items()}  # type: ignore[attr-defined]
    assert set(periods) == set(FIELDS)
    assert len(periods["state_out_ns"]) == 100  # 0.5 s of 5 ms periods
    slept = periods["deadline_ns"] > 0
    deadlines = periods["deadline_ns"][slept]
    assert len(deadlines) > 0
    # the pacer's deadlines sit on the 5 ms grid of its first one (no answer window here)
    offsets = (deadlines - deadlines[0]) % PERIOD_NS
    assert np.all(np.minimum(offsets, PERIOD_NS - offsets) < 2_000)
    assert np.all(periods["wake_ns"][slept] >= deadlines - 2_000)  # a sleep never ends early
    assert np.all(periods["physics_ns"] > 0) and np.all(periods["publish_ns"] > 0)
    summary = out["summary"]
    assert isinstance(summary, dict) and summary["periods"] == 80  # the first fifth is start-up
    assert summary["median_period"]["physics_ms"] > 0 and summary["late_periods"] >= 0
    assert "tick_timing" in out["stats"]  # type: ignore[operator]


def test_answer_window_holds_the_next_step_after_a_state_without_moving_the_schedule(tmp_path: Path) -> None:
    out = run_sim(tmp_path, answer_window=0.5)
    periods = {k: np.array(v) for k, v in out["periods"].items()}  # type: ignore[attr-defined]
    deadline, state_out = periods["deadline_ns"][1:], periods["state_out_ns"][:-1]
    slept = deadline > 0
    # each wake-up is at least half a period (2.5 ms) after the previous state went out ...
    assert np.all(deadline[slept] - state_out[slept] >= PERIOD_NS // 2 - 2_000)
    # ... and is either on the 5 ms grid or held back by exactly that window
    first = deadline[slept][0]
    offsets = (deadline[slept] - first) % PERIOD_NS
    on_grid = np.minimum(offsets, PERIOD_NS - offsets) < 2_000
    held = np.abs(deadline[slept] - state_out[slept] - PERIOD_NS // 2) < 2_000
    assert np.all(on_grid | held)


@pytest.mark.parametrize("window", [-0.1, 1.5])
def test_answer_window_outside_a_period_is_refused(window: float) -> None:
    with pytest.raises(ValueError, match="answer_window"):
        SimConfig(answer_window=window)
