"""``services.ticks``: one periodic loop on sim time, the same way when the clock pauses, jumps or
goes away, and a lockstep participant that holds the delivery until it has answered."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import pytest

from schemas.base import Message
from schemas.lockstep import LockstepAck
from schemas.robot import Clock
from services.lockstep import on_grid
from services.memory_bus import MemoryBus, MemoryNetwork
from services.subscription import Received
from services.ticks import Tick, ticks

MS = 1_000_000


class Loop:
    """A ``ticks`` loop on its own thread, recording the ticks it got."""

    def __init__(self, bus: MemoryBus, period_s: float, participant: str | None = None) -> None:
        self.stop = threading.Event()
        self.got: list[Tick] = []
        self.seen: list[list[int]] = []
        self._iterator: Iterator[Tick] = ticks(bus, period_s, self.stop, participant, poll_s=0.01, quiet_after_s=0.2)
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        for tick in self._iterator:
            self.got.append(tick)

    def __enter__(self) -> Loop:
        self.thread.start()
        time.sleep(0.05)
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop.set()
        self.thread.join(timeout=5)
        assert not self.thread.is_alive()


def clock(bus: MemoryBus, stamp_ns: int, lockstep: bool = False) -> None:
    pub = bus.publisher("sim/clock")
    pub.publish(Clock(header=pub.header(stamp_ns), lockstep=lockstep))


def settle(condition, timeout_s: float = 2.0) -> bool:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.002)
    return False


def test_on_grid_picks_the_first_tick_at_or_after_each_multiple() -> None:
    tick = 5 * MS
    period = round(1e9 / 15)  # 66.67 ms: not a multiple of the tick
    due = [s for s in range(0, 1_000 * MS, tick) if on_grid(s, period, tick)]
    assert [d // MS for d in due[:4]] == [0, 70, 135, 205]  # 3 x 66,666,667 ns is just past 200 ms
    assert len(due) == 15
    assert all(on_grid(s, tick, tick) for s in range(0, 100 * MS, tick))  # a 200 Hz loop answers every tick


def test_a_loop_ticks_on_its_grid_and_a_jump_is_one_tick_that_says_what_it_skipped() -> None:
    network = MemoryNetwork()
    master, service = MemoryBus(network), MemoryBus(network)
    with Loop(service, 0.010) as loop:
        for stamp in range(0, 50 * MS, 5 * MS):  # a 200 Hz clock: the 10 ms loop ticks every other one
            clock(master, stamp)
            assert settle(lambda n=stamp // (10 * MS) + 1: len(loop.got) == n)
        clock(master, 200 * MS)  # the sim jumped (or the loop fell behind)
        assert settle(lambda: len(loop.got) == 6)
    assert [t.stamp_ns // MS for t in loop.got] == [0, 10, 20, 30, 40, 200]
    assert [t.skipped for t in loop.got] == [0, 0, 0, 0, 0, 15]


def test_time_going_back_restarts_the_grid(caplog: pytest.LogCaptureFixture) -> None:
    network = MemoryNetwork()
    master, service = MemoryBus(network), MemoryBus(network)
    with caplog.at_level("INFO", logger="surrogate.ticks"), Loop(service, 0.010) as loop:
        for stamp in (0, 10 * MS, 20 * MS):
            clock(master, stamp)
            assert settle(lambda s=stamp: bool(loop.got) and loop.got[-1].stamp_ns == s)
        clock(master, 5 * MS)  # a replay looped, a sim restarted
        assert settle(lambda: loop.got[-1].stamp_ns == 5 * MS)
    assert "went back" in caplog.text


def test_a_paused_or_vanished_clock_gives_no_ticks_and_is_said_once(caplog: pytest.LogCaptureFixture) -> None:
    network = MemoryNetwork()
    master, service = MemoryBus(network), MemoryBus(network)
    with caplog.at_level("INFO", logger="surrogate.ticks"), Loop(service, 0.010) as loop:
        clock(master, 0)
        assert settle(lambda: len(loop.got) == 1)
        time.sleep(0.5)  # paused: no clock
        assert len(loop.got) == 1
        clock(master, 10 * MS)
        assert settle(lambda: len(loop.got) == 2)
    said = [r.getMessage() for r in caplog.records]
    assert sum("no sim/clock" in s for s in said) == 1 and any("is back" in s for s in said)


def test_a_lockstep_participant_answers_every_tick_and_holds_delivery_until_it_has() -> None:
    network = MemoryNetwork()
    master = MemoryBus(network, threaded_delivery=False)
    service = MemoryBus(network, threaded_delivery=True)  # as on Zenoh: delivery on a thread of its own
    acks: list[int] = []
    master.subscribe("lockstep/ack", callback=lambda item: acks.append(_stamp(item)))
    seen_in_body: list[int] = []
    counter = service.subscribe("cmd/grasp")  # anything the body reads
    stop = threading.Event()

    def body() -> None:
        for tick in ticks(service, 0.005, stop, participant="ctrl", poll_s=0.01):
            seen_in_body.append(len(counter.drain()))
            time.sleep(0.02)  # a slow body: nothing that arrives meanwhile may be seen at this tick
            assert tick.lockstep

    thread = threading.Thread(target=body, daemon=True)
    thread.start()
    assert settle(lambda: any("lockstep/ctrl/5000000" in k for k in network.tokens()))
    from schemas.robot import GraspCommand

    grasp = master.publisher("cmd/grasp")
    for i in range(5):
        clock(master, i * 5 * MS, lockstep=True)
        # published during the tick's body: delivered only after the body has answered
        grasp.publish(GraspCommand(header=grasp.header(i), hand="left", action="grasp"))
        assert settle(lambda i=i: len(acks) == i + 1), f"tick {i} not answered"
    stop.set()
    thread.join(timeout=5)
    service.close()
    assert acks == [i * 5 * MS for i in range(5)]
    assert seen_in_body == [0, 1, 1, 1, 1], "each tick sees exactly the samples sent before it"
    assert not any("lockstep/ctrl" in k for k in network.tokens()), "the token goes with the loop"


def _stamp(item: Received[Message]) -> int:
    assert isinstance(item.message, LockstepAck) and item.message.participant == "ctrl"
    return item.message.header.stamp_ns
