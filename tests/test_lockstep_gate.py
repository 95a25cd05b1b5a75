"""The lockstep master's gate: who is due at a tick, waiting for their answers, timeouts that are
counted and named, participants that leave, and the start that waits for the named ones."""

from __future__ import annotations

import threading

import pytest

from schemas.lockstep import LockstepAck
from schemas.registry import lockstep_token_key, parse_lockstep_token
from services.lockstep import LockstepGate
from services.memory_bus import MemoryBus, MemoryNetwork

MS = 1_000_000


def ack(bus: MemoryBus, name: str, stamp_ns: int, period_ns: int) -> None:
    pub = bus.publisher("lockstep/ack")
    pub.publish(LockstepAck(header=pub.header(stamp_ns), participant=name, period_ns=period_ns))


def test_tokens_name_participants_and_their_periods() -> None:
    key = lockstep_token_key("camera", 66_666_667, "robot_2")
    assert key == "robot_2/lockstep/camera/66666667"
    assert parse_lockstep_token(key, "robot_2") == ("camera", 66_666_667)
    assert parse_lockstep_token("robot_2/health/camera", "robot_2") is None
    assert parse_lockstep_token(key, "surrogate") is None


def test_the_gate_waits_for_exactly_the_participants_due() -> None:
    network = MemoryNetwork()
    sim, ctrl, camera = MemoryBus(network), MemoryBus(network), MemoryBus(network)
    gate = LockstepGate(sim, tick_ns=5 * MS, timeout_s=30.0)
    ctrl.declare_token(lockstep_token_key("head", 5 * MS))
    camera.declare_token(lockstep_token_key("camera", 66_666_667))
    assert gate.participants == {"head": 5 * MS, "camera": 66_666_667}
    assert (
        gate.due(0) == ["camera", "head"] and gate.due(5 * MS) == ["head"] and gate.due(70 * MS) == ["camera", "head"]
    )
    stop = threading.Event()
    ack(ctrl, "head", 5 * MS, 5 * MS)
    assert gate.wait(5 * MS, stop) == []  # only head was due, and it answered
    done = threading.Event()
    threading.Thread(target=lambda: (gate.wait(70 * MS, stop), done.set()), daemon=True).start()
    ack(ctrl, "head", 70 * MS, 5 * MS)
    assert not done.wait(0.2), "the camera is due at 70 ms and has not answered"
    ack(camera, "camera", 70 * MS, 66_666_667)
    assert done.wait(5.0)
    assert not gate.timeouts
    gate.close()


def test_a_silent_participant_times_out_counted_and_named_and_one_that_leaves_is_not_waited_for(
    caplog: pytest.LogCaptureFixture,
) -> None:
    network = MemoryNetwork()
    sim, ctrl, eyes = MemoryBus(network), MemoryBus(network), MemoryBus(network)
    gate = LockstepGate(sim, tick_ns=5 * MS, timeout_s=0.1)
    ctrl.declare_token(lockstep_token_key("head", 5 * MS))
    undeclare = eyes.declare_token(lockstep_token_key("eyes", 5 * MS))
    stop = threading.Event()
    ack(ctrl, "head", 0, 5 * MS)
    assert gate.wait(0, stop) == ["eyes"]
    assert gate.timeouts == {"eyes": 1} and "eyes did not answer the tick at 0.000 s" in caplog.text
    undeclare()  # the eyes controller stopped: the sim steps on without it
    ack(ctrl, "head", 5 * MS, 5 * MS)
    assert gate.wait(5 * MS, stop) == [] and gate.timeouts == {"eyes": 1}
    gate.close()


def test_the_start_waits_for_the_named_participants() -> None:
    network = MemoryNetwork()
    sim, late = MemoryBus(network), MemoryBus(network)
    gate = LockstepGate(sim, tick_ns=5 * MS)
    stop = threading.Event()
    assert gate.wait_for_participants(["camera"], stop, timeout_s=0.05) == ["camera"]
    threading.Timer(0.1, lambda: late.declare_token(lockstep_token_key("camera", 66_666_667))).start()
    assert gate.wait_for_participants(["camera"], stop, timeout_s=10.0) == []
    gate.close()
