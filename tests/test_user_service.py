"""The ``user`` service loop on the in-memory bus: attention on change and at 10 Hz, feedback from
intents, and bad input (malformed or repeated-frequency stimulus sets, malformed intents) survived."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from schemas.bci import Attention, Intent, Stimulus, StimulusSet
from schemas.registry import key_for
from schemas.robot import Clock
from services.memory_bus import MemoryBus, MemoryNetwork
from services.user.config import UserConfig
from services.user.main import run

SCENARIO = """
stimuli:
  - {id: forward, frequency_hz: 6, kind: direction, target: forward}
  - {id: stop, frequency_hz: 10, kind: stop, target: stop}
script:
  - rest: 1
  - go: forward
  - select: stop
"""
STIMULI = [
    Stimulus(id="forward", frequency_hz=6, kind="direction", target="forward"),
    Stimulus(id="stop", frequency_hz=10, kind="stop", target="stop"),
]


class Harness:
    def __init__(self, tmp_path: Path, **overrides: object) -> None:
        path = tmp_path / "scenario.yaml"
        path.write_text(SCENARIO)
        self.cfg = UserConfig(scenario=str(path), gaze_jitter_s=0.0, **overrides)  # type: ignore[arg-type]
        self.network = MemoryNetwork()
        self.bus = MemoryBus(self.network, role="evaluator")  # the test reads user/attention
        self.attention: list[Attention] = []
        self.bus.subscribe("user/attention", callback=lambda r: self.attention.append(r.message))  # type: ignore[arg-type]
        self.user_bus = MemoryBus(self.network)
        self.clock = self.bus.publisher("sim/clock")
        self.stimuli = self.bus.publisher("ui/stimuli")
        self.intents = self.bus.publisher("bci/intent")
        self.now_ns = 0
        self.stop = threading.Event()
        self.thread = threading.Thread(target=run, args=(self.user_bus, self.cfg, self.stop), daemon=True)

    def offer(self, stimuli: list[Stimulus] = STIMULI, set_id: int = 0) -> None:
        self.stimuli.publish(StimulusSet(header=self.stimuli.header(self.now_ns), set_id=set_id, stimuli=stimuli))

    def tick(self, seconds: float) -> None:
        for _ in range(round(seconds / 0.01)):
            self.clock.publish(Clock(header=self.clock.header(self.now_ns)))
            self.now_ns += 10_000_000
            time.sleep(0.002)

    def attending(self) -> str:
        return self.attention[-1].stimulus_id

    def close(self) -> None:
        self.stop.set()
        self.thread.join(timeout=5)
        assert not self.thread.is_alive()


@pytest.fixture()
def harness(tmp_path: Path):  # type: ignore[no-untyped-def]
    h = Harness(tmp_path)
    h.thread.start()
    yield h
    h.close()


def wait_for(condition, timeout_s: float = 2.0) -> bool:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.01)
    return False


def test_follows_the_script_with_feedback_and_publishes_at_ten_hz(harness: Harness) -> None:
    harness.tick(0.2)
    harness.offer()
    harness.tick(1.8)  # 1 s rest, then 0.5 s gaze shift to forward
    assert wait_for(lambda: harness.attending() == "forward")
    arrival = next(a for a in harness.attention if a.stimulus_id == "forward")
    assert arrival.frequency_hz == 6 and arrival.intention == "go forward" and arrival.set_id == 0
    start = next(a for a in harness.attention if a.intention == "rest" and a.set_id == 0).header.stamp_ns
    assert (arrival.header.stamp_ns - start) * 1e-9 == pytest.approx(1.5, abs=0.05)
    harness.intents.publish(
        Intent(
            header=harness.intents.header(harness.now_ns),
            set_id=0,
            stimulus_id="forward",
            frequency_hz=6,
            kind="direction",
            target="forward",
            confidence=3.0,
        )
    )
    harness.tick(0.5)  # reaction 0.3 s
    assert wait_for(lambda: harness.attending() == "")
    harness.tick(1.6)  # gap 1 s + shift 0.5 s
    assert wait_for(lambda: harness.attending() == "stop")
    stamps = np.array([a.header.stamp_ns for a in harness.attention]) * 1e-9
    gaps = np.diff(stamps)
    assert gaps.max() <= 0.1 + 0.02  # at least 10 Hz of sim time
    assert np.median(gaps) == pytest.approx(0.1, abs=0.02)


def test_bad_stimulus_sets_and_intents_are_rejected_and_the_user_keeps_going(
    harness: Harness, caplog: pytest.LogCaptureFixture
) -> None:
    harness.tick(0.1)
    key = key_for("ui/stimuli")
    repeated = {"header": {"stamp_ns": 1}, "set_id": 1, "stimuli": [s.model_dump() for s in STIMULI]}
    repeated["stimuli"][1]["frequency_hz"] = 6.0
    harness.bus.put_raw(key, json.dumps(repeated).encode())
    harness.bus.put_raw(key, b"{not json")  # counted; the log line is rate-limited per key
    harness.bus.put_raw(key_for("bci/intent"), b'{"header": {"stamp_ns": 1}, "set_id": -3}')
    rejected, _ = harness.user_bus.counters()
    assert rejected[key] == 2 and rejected[key_for("bci/intent")] == 1
    messages = " ".join(r.getMessage() for r in caplog.records)
    assert "stimulus frequencies repeat: [6.0, 6.0]" in messages and "invalid Intent: set_id" in messages
    harness.offer()
    harness.tick(1.7)
    assert wait_for(lambda: harness.attending() == "forward")


def test_exits_when_the_script_is_done(tmp_path: Path) -> None:
    h = Harness(tmp_path, exit_when_done=True, max_dwell_s=1.0, between_commands_s=0.2)
    h.thread.start()
    h.tick(0.1)
    h.offer()
    h.tick(6.0)  # rest 1 + 2 x (shift 0.5 + dwell 1 + gap 0.2): the user gives up on both
    h.thread.join(timeout=3)
    assert not h.thread.is_alive()
    assert h.attention[-1].stimulus_id == "" and h.attention[-1].intention == "done"


def test_a_missing_scenario_leaves_the_user_resting(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    h = Harness(tmp_path)
    h.cfg = UserConfig(scenario=str(tmp_path / "gone.yaml"))
    h.thread = threading.Thread(target=run, args=(h.user_bus, h.cfg, h.stop), daemon=True)
    h.thread.start()
    try:
        h.tick(0.1)
        h.offer()
        h.tick(1.0)
        assert wait_for(lambda: bool(h.attention)) and {a.stimulus_id for a in h.attention} == {""}
        assert any("gone.yaml not found" in r.getMessage() for r in caplog.records)
    finally:
        h.close()
