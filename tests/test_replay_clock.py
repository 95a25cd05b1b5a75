"""Replay without a recorded clock: ``surrogate replay --clock HZ`` publishes ``sim/clock`` from
the recording's time, at ``--rate 2`` with ``real_time_factor`` 2, and a service that waits for
sim time follows it; a recording with its own clock keeps it."""

from __future__ import annotations

import subprocess
import threading
import time
from pathlib import Path

import pytest
from conftest import REPO, surrogate_command

from schemas.base import Header
from schemas.registry import key_for
from schemas.robot import Clock, JointState
from services.bus import open_bus
from services.clock import SimClock
from services.config import BusConfig
from services.memory_bus import MemoryBus
from services.recorder.writer import McapRecording
from services.replay.clock_ticks import ClockTicks
from services.replay.main import ReplayConfig, play_once, synthesised_clock_hz
from services.replay.pacing import Pacer
from services.replay.selection import Selection

NS = "surrogate"
JOINTS = key_for("sim/joint_states")
CLOCK = key_for("sim/clock")
START_NS = 1_700_000_000_000_000_000  # wall-clock log times, as the recorder writes them
STEP_NS = 5_000_000  # 200 Hz


def recording_without_clock(path: Path, seconds: float = 1.0, with_clock: bool = False) -> Path:
    """Joint states at 200 Hz stamped 0 (no clock ran when they were published)."""
    rec = McapRecording(path, NS, {})
    for i in range(round(seconds * 1e9 / STEP_NS)):
        state = JointState(header=Header(stamp_ns=0, seq=i), name=["a"], position=[0.01 * i])
        rec.write(JOINTS, state.model_dump_json().encode(), START_NS + i * STEP_NS)
        if with_clock and i % 2 == 0:
            rec.write(
                CLOCK,
                Clock(header=Header(stamp_ns=i * STEP_NS, seq=i)).model_dump_json().encode(),
                START_NS + i * STEP_NS,
            )
    rec.close()
    return path


def test_ticks_are_rate_over_hz_apart_in_log_time_and_start_at_sim_time_zero() -> None:
    ticks = ClockTicks(hz=50, rate=2.0, origin_log_ns=START_NS)
    assert ticks.spacing_ns == 40_000_000  # 50 Hz of wall time at twice real time
    assert list(ticks.due(START_NS)) == [START_NS]
    assert list(ticks.due(START_NS + 100_000_000)) == [START_NS + 40_000_000, START_NS + 80_000_000]
    assert list(ticks.due(START_NS + 100_000_000)) == []  # nothing twice
    assert ticks.stamp_ns(START_NS + 80_000_000) == 80_000_000
    with pytest.raises(ValueError, match="positive number of Hz, got 0"):
        ClockTicks(0, 1.0, 0)
    with pytest.raises(ValueError, match="needs --rate > 0"):
        ClockTicks(50, 0.0, 0)
    with pytest.raises(ValueError, match="--clock needs --rate > 0"):
        ReplayConfig(clock_hz=50, rate=0)


def test_one_pass_interleaves_ticks_with_the_messages_at_rate_2(tmp_path: Path) -> None:
    path = recording_without_clock(tmp_path / "noclock.mcap")
    cfg = ReplayConfig(files=[path], rate=2.0, clock_hz=50)
    assert synthesised_clock_hz(cfg, NS) == 50
    bus = MemoryBus()
    sent = play_once(bus, cfg, Selection(NS, NS), Pacer(cfg.rate), threading.Event(), clock_hz=50)
    assert sent == 200
    clocks = [Clock.model_validate_json(p) for k, p in bus.network.log if k == CLOCK]
    assert [c.header.stamp_ns for c in clocks] == [k * 40_000_000 for k in range(25)]  # 1 s of recording
    assert all(c.real_time_factor == 2.0 for c in clocks)
    assert [c.header.seq for c in clocks] == list(range(25))
    order = [k for k, _ in bus.network.log]
    assert order[0] == CLOCK and order.count(JOINTS) == 200
    # each tick goes out before the messages logged at or after its time: tick k precedes message 8k
    joints_before = [order[:i].count(JOINTS) for i, k in enumerate(order) if k == CLOCK]
    assert joints_before == [8 * k for k in range(25)]


def test_a_recorded_clock_wins_over_clock_hz(tmp_path: Path) -> None:
    path = recording_without_clock(tmp_path / "clock.mcap", 0.1, with_clock=True)
    assert synthesised_clock_hz(ReplayConfig(files=[path], clock_hz=50), NS) == 0
    assert synthesised_clock_hz(ReplayConfig(files=[path], clock_hz=50, recorded_clock=False), NS) == 50


@pytest.mark.slow
def test_replay_clock_drives_a_service_waiting_for_sim_time(tmp_path: Path, router: BusConfig) -> None:
    path = recording_without_clock(tmp_path / "noclock.mcap", seconds=3.0)
    with open_bus(router) as bus:
        clock = SimClock(bus)  # what every service stamps with
        replay = subprocess.Popen(
            surrogate_command("replay", str(path), "--clock", "100", "--rate", "2", "--connect", router.connect[0]),
            cwd=REPO,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        try:
            assert clock.wait_started(timeout=20), "no sim/clock from the replay"
            assert clock.wait_until_ns(500_000_000, timeout=10)
            wall_0, sim_0 = time.monotonic(), clock.now_ns()
            assert clock.wait_until_ns(2_500_000_000, timeout=10), "sim time stopped short of 2.5 s"
            pace = (clock.now_ns() - sim_0) * 1e-9 / (time.monotonic() - wall_0)
            assert clock.real_time_factor == 2.0
            output, _ = replay.communicate(timeout=30)
        finally:
            if replay.poll() is None:
                replay.kill()
                replay.wait()
            clock.close()
    print(f"sim time advanced {pace:.2f}x wall time at --rate 2")
    assert 1.5 < pace < 2.5
    assert replay.returncode == 0, output
    assert "publishing one at 100 Hz" in output
