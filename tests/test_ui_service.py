"""The ``ui`` service loop on the in-memory bus: what it publishes, and how it survives bad input."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np
import pytest

from schemas.base import Header, Message
from schemas.bci import StimulusSet
from schemas.foxglove import CompressedImage
from schemas.planner import PlannerState
from schemas.robot import Clock
from services.image_codec import compressed_rgb
from services.memory_bus import MemoryBus, MemoryNetwork
from services.ui.config import UiConfig
from services.ui.main import run


class Harness:
    def __init__(self, cfg: UiConfig) -> None:
        self.network = MemoryNetwork()
        self.test_bus = MemoryBus(self.network)
        self.stimuli: list[StimulusSet] = []
        self.views: list[CompressedImage] = []
        self.test_bus.subscribe("ui/stimuli", callback=lambda r: self.stimuli.append(r.message))  # type: ignore[arg-type]
        self.test_bus.subscribe("ui/view", callback=lambda r: self.views.append(r.message))  # type: ignore[arg-type]
        self.clock = self.test_bus.publisher("sim/clock")
        self.now_ns = 0
        self.stop = threading.Event()
        self.thread = threading.Thread(target=run, args=(MemoryBus(self.network), cfg, self.stop), daemon=True)

    def tick(self, seconds: float, wall_per_tick_s: float = 0.004) -> None:
        for _ in range(round(seconds / 0.01)):
            self.clock.publish(Clock(header=self.clock.header(self.now_ns)))
            self.now_ns += 10_000_000
            time.sleep(wall_per_tick_s)

    def publish(self, name: str, message: Message) -> None:
        self.test_bus.publisher(name).publish(message)


@pytest.fixture()
def harness(request: pytest.FixtureRequest) -> Iterator[Harness]:
    cfg = getattr(request, "param", UiConfig())
    h = Harness(cfg)
    h.thread.start()
    yield h
    h.stop.set()
    h.thread.join(timeout=5)
    assert not h.thread.is_alive()


def decode(view: CompressedImage) -> np.ndarray:
    image = cv2.imdecode(np.frombuffer(view.data, np.uint8), cv2.IMREAD_COLOR)
    assert image is not None
    return image


def test_publishes_stimuli_on_start_and_every_second_and_views_at_their_rate(harness: Harness) -> None:
    harness.tick(2.55)
    time.sleep(0.1)
    stamps_s = [m.header.stamp_ns * 1e-9 for m in harness.stimuli]
    assert stamps_s[0] < 0.05 and len(stamps_s) == 3
    assert np.diff(stamps_s) == pytest.approx([1.0, 1.0], abs=0.03)
    assert [s.id for s in harness.stimuli[0].stimuli] == ["forward", "left", "right", "stop"]
    assert {m.set_id for m in harness.stimuli} == {0}
    view_stamps = np.array([v.header.stamp_ns for v in harness.views]) * 1e-9
    assert np.all(np.diff(view_stamps) >= 1 / 15 - 0.011)  # never faster than 15 Hz of sim time
    assert len(view_stamps) >= 0.6 * 2.5 * 15  # and close to it when the machine keeps up
    assert harness.views[0].format == "jpeg" and decode(harness.views[0]).shape == (480, 640, 3)


def test_draws_over_a_fresh_camera_image_and_falls_back_when_it_goes_stale(harness: Harness) -> None:
    harness.tick(0.2)
    header = Header(stamp_ns=harness.now_ns, frame_id="camera")
    red = np.zeros((240, 320, 3), np.uint8)
    red[:, :, 0] = 200
    harness.publish(
        "sim/camera/rgb",
        compressed_rgb(header, red),
    )
    harness.tick(0.3)
    time.sleep(0.05)
    fresh = decode(harness.views[-1])
    assert fresh.shape == (240, 320, 3) and fresh[120, 160, 2] > 150  # BGR: red channel last
    harness.tick(1.3)  # camera image now older than camera_timeout_s
    time.sleep(0.05)
    assert decode(harness.views[-1]).shape == (480, 640, 3)


def test_planner_state_switches_to_its_named_set(tmp_path: Path) -> None:
    path = tmp_path / "sets.yaml"
    path.write_text("""
stimulus_sets:
  directional_navigation: [{id: forward, frequency_hz: 6, kind: direction, target: forward}]
  manipulation: [{id: can, frequency_hz: 8, kind: object, target: can}, {id: stop, frequency_hz: 10, kind: stop, target: stop}]
""")
    h = Harness(UiConfig(scenario=str(path)))
    h.thread.start()
    try:
        h.tick(0.3)
        h.publish("planner/state", PlannerState(header=Header(stamp_ns=h.now_ns), state="manipulation"))
        h.tick(0.2)
        time.sleep(0.05)
        latest = h.stimuli[-1]
        assert latest.set_id == 1 and [s.id for s in latest.stimuli] == ["can", "stop"]
        assert latest.header.stamp_ns - h.stimuli[0].header.stamp_ns < 0.6e9  # published on change, not a second later
    finally:
        h.stop.set()
        h.thread.join(timeout=5)


def test_missing_scenario_keeps_the_service_up_offering_nothing(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    h = Harness(UiConfig(scenario=str(tmp_path / "missing.yaml")))
    h.thread.start()
    try:
        h.tick(0.3)
        time.sleep(0.05)
        assert h.stimuli and h.stimuli[-1].stimuli == []
        assert h.views  # still drawing the view
        assert any("missing.yaml not found" in r.getMessage() for r in caplog.records)
    finally:
        h.stop.set()
        h.thread.join(timeout=5)
    assert not h.thread.is_alive()
