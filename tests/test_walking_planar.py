"""The planar walking stand-in: requests take effect at the end of the 0.7 s step, a silent planner stops it."""

from __future__ import annotations

import threading
import time

import pytest
from pydantic import ValidationError

from schemas.base import Header
from schemas.robot import BaseVelocity, Clock
from services.memory_bus import MemoryBus, MemoryNetwork
from services.walking.main import WalkingConfig, run
from services.walking.planar import PlanarWalker


def test_a_request_takes_effect_at_the_next_step_boundary_and_stop_within_one_step() -> None:
    walker = PlanarWalker()
    walker.request(0.1, 0.0, 0.2)
    assert walker.step(0.65).command.is_stop
    out = walker.step(0.7)
    assert out.changed and out.command.v_mps == 0.1
    walker.request(0.0, 0.0, 0.71)  # stop just after a boundary: the worst case, one whole step
    assert walker.step(1.39).command.v_mps == 0.1
    assert walker.step(1.4).command.is_stop


def test_requests_beyond_the_bounds_are_clamped_and_non_finite_ones_stop() -> None:
    walker = PlanarWalker()
    cmd = walker.request(0.5, -1.0, 0.0)
    assert (cmd.v_mps, cmd.w_rps) == (0.1, -0.15)
    assert walker.request(-0.2, 0.0, 0.1).v_mps == 0.0  # the walk never goes backwards
    assert walker.request(float("nan"), 0.0, 0.2).is_stop


def test_a_planner_that_falls_silent_stops_the_walk_at_a_step_end() -> None:
    walker = PlanarWalker(request_timeout_s=2.1)
    walker.request(0.1, 0.0, 0.0)
    assert walker.step(0.1).command.v_mps == 0.1
    assert walker.step(2.0).command.v_mps == 0.1
    timed_out = walker.step(2.2)
    assert "no planner/base_velocity" in timed_out.note and timed_out.command.v_mps == 0.1
    assert walker.step(2.8).command.is_stop


def test_the_walking_pattern_generator_is_not_built_so_planar_is_required() -> None:
    with pytest.raises(ValidationError, match="only --planar"):
        WalkingConfig()


def test_service_turns_planner_requests_into_base_commands_on_step_boundaries() -> None:
    network = MemoryNetwork()
    test_bus = MemoryBus(network)
    commands: list[BaseVelocity] = []
    test_bus.subscribe("cmd/base_velocity", callback=lambda r: commands.append(r.message))  # type: ignore[arg-type]
    clock, request = test_bus.publisher("sim/clock"), test_bus.publisher("planner/base_velocity")
    stop = threading.Event()
    thread = threading.Thread(target=run, args=(MemoryBus(network), WalkingConfig(planar=True), stop), daemon=True)
    thread.start()
    try:
        for k in range(0, 200):  # 2 s of sim time at 10 ms
            now_ns = k * 10_000_000
            if k == 30:
                request.publish(BaseVelocity(header=Header(stamp_ns=now_ns), linear_mps=0.1, angular_radps=0.0))
            clock.publish(Clock(header=clock.header(now_ns)))
            time.sleep(0.003)
        time.sleep(0.1)
    finally:
        stop.set()
        thread.join(timeout=5)
    moving = [c for c in commands if c.linear_mps > 0]
    assert moving, f"no walking command among {len(commands)}"
    assert moving[0].header.stamp_ns == pytest.approx(0.7e9, abs=0.06e9)  # the end of the step, not at 0.3 s
    assert all(c.linear_mps == 0 for c in commands if c.header.stamp_ns < 0.65e9)
