"""Feeding on the receive thread when nothing waits: arrival order still holds across inline and
threaded feeds, a callback runs inline only once it has proven short, a slow one goes back to the
delivery thread, and what may block or is large never runs on the receive thread."""

from __future__ import annotations

import threading
import time

from schemas.base import Header
from schemas.registry import QueuePolicy, key_for
from schemas.robot import BaseVelocity, JointState
from services.delivery import INLINE_CALLBACK_MAX_BYTES, PROBATION_SAMPLES, Delivery
from services.subscription import Received, Subscription

NS = "surrogate"
JOINTS = key_for("sim/joint_states")
BASE = key_for("cmd/base_velocity")
RECEIVE_THREAD = "receive"


def joints(i: int, n: int = 1) -> bytes:
    state = JointState(header=Header(stamp_ns=i, seq=i), name=[f"j{k}" for k in range(n)], position=[float(i)] * n)
    return state.model_dump_json().encode()


def base(i: int) -> bytes:
    return BaseVelocity(header=Header(stamp_ns=i, seq=i), linear_mps=0.1, angular_radps=0.0).model_dump_json().encode()


class FeedOrder(Subscription):  # type: ignore[type-arg]
    """A subscription that notes every feed (key, payload, thread) in a shared list."""

    def __init__(self, log: list[tuple[str, bytes, str]], *args, **kwargs) -> None:  # type: ignore[no-untyped-def]
        super().__init__(*args, **kwargs)
        self._log = log

    def feed(self, key: str, payload: bytes, receive_ns: int | None = None, binary=None) -> None:  # type: ignore[no-untyped-def]
        self._log.append((key, payload, threading.current_thread().name))
        super().feed(key, payload, receive_ns, binary)


def wait_idle(delivery: Delivery, timeout_s: float = 5.0) -> None:
    deadline = time.monotonic() + timeout_s
    while delivery.undelivered and time.monotonic() < deadline:
        time.sleep(0.0005)
    assert delivery.undelivered == 0, "the delivery thread did not catch up"


def on_receive_thread(target) -> None:  # type: ignore[no-untyped-def]
    """Run ``target`` on a thread named like the transport's, so feeds show where they ran."""
    thread = threading.Thread(target=target, name=RECEIVE_THREAD)
    thread.start()
    thread.join(30)
    assert not thread.is_alive()


def test_arrival_order_holds_when_feeds_switch_between_inline_and_the_thread() -> None:
    delivery = Delivery()
    fed: list[tuple[str, bytes, str]] = []

    def sometimes_slow(item: Received) -> None:  # type: ignore[type-arg]
        if item.message.header.seq % 25 == 0:
            time.sleep(0.003)  # an overrun: back on the thread, with a backlog behind it

    queue_sub = FeedOrder(fed, JOINTS, NS, QueuePolicy.LATEST, depth=10_000)
    callback_sub = FeedOrder(fed, BASE, NS, QueuePolicy.LOSSLESS, callback=sometimes_slow)
    sent: list[tuple[str, bytes]] = []

    def send() -> None:
        for i in range(600):
            sub, key, payload = (queue_sub, JOINTS, joints(i)) if i % 3 else (callback_sub, BASE, base(i))
            sent.append((key, payload))
            delivery.put(sub, key, payload)
            if i % 7 == 0:
                wait_idle(delivery)  # let some go inline
            elif i % 50 == 0:
                time.sleep(0.001)

    on_receive_thread(send)
    delivery.close()
    assert [(key, payload) for key, payload, _ in fed] == sent
    threads = {thread for _, _, thread in fed}
    assert threads == {RECEIVE_THREAD, "delivery"}, "both paths were taken"
    assert 0 < delivery.delivered_inline < delivery.delivered == len(sent)
    assert queue_sub.received + callback_sub.received == len(sent)


def test_a_callback_runs_inline_only_after_its_probation_and_goes_back_when_slow() -> None:
    # A budget no descheduling on a loaded machine reaches, and an overrun far past it: the test
    # judges the probation logic, not this machine's scheduling.
    delivery = Delivery(inline_budget_ns=200_000_000)
    ran_on: list[str] = []
    slow = threading.Event()

    def callback(item: Received) -> None:  # type: ignore[type-arg]
        ran_on.append(threading.current_thread().name)
        if slow.is_set():
            slow.clear()
            time.sleep(0.5)

    sub = Subscription(BASE, NS, QueuePolicy.LOSSLESS, callback=callback)

    def send(n: int, start: int) -> None:
        for i in range(start, start + n):
            delivery.put(sub, BASE, base(i))
            wait_idle(delivery)

    on_receive_thread(lambda: send(PROBATION_SAMPLES + 10, 0))
    assert ran_on[:PROBATION_SAMPLES] == ["delivery"] * PROBATION_SAMPLES, "on probation first"
    assert set(ran_on[PROBATION_SAMPLES:]) == {RECEIVE_THREAD}, "then inline"
    ran_on.clear()
    slow.set()
    on_receive_thread(lambda: send(2 * PROBATION_SAMPLES + 5, 100))
    assert ran_on[0] == RECEIVE_THREAD, "the slow run itself was inline (once)"
    assert ran_on[1 : 1 + 2 * PROBATION_SAMPLES] == ["delivery"] * (2 * PROBATION_SAMPLES), "a longer probation"
    assert set(ran_on[1 + 2 * PROBATION_SAMPLES :]) == {RECEIVE_THREAD}
    delivery.close()


def test_callbacks_that_may_block_or_carry_large_payloads_never_run_inline() -> None:
    delivery = Delivery()
    ran_on: list[str] = []
    record = lambda item: ran_on.append(threading.current_thread().name)  # noqa: E731
    blocking = Subscription(BASE, NS, QueuePolicy.LOSSLESS, callback=record)
    blocking.callback_may_block = True
    large = Subscription(JOINTS, NS, QueuePolicy.LATEST, callback=record)
    big = joints(0, n=1500)
    assert len(big) > INLINE_CALLBACK_MAX_BYTES

    def send() -> None:
        for i in range(PROBATION_SAMPLES + 20):
            delivery.put(blocking, BASE, base(i))
            wait_idle(delivery)
            delivery.put(large, JOINTS, big)
            wait_idle(delivery)

    on_receive_thread(send)
    delivery.close()
    assert len(ran_on) == 2 * (PROBATION_SAMPLES + 20) and set(ran_on) == {"delivery"}


def test_nothing_is_fed_inline_while_a_callback_holds_the_delivery() -> None:
    """What lockstep relies on: a sample that arrives while the clock's callback waits is not
    seen by anyone until that callback returns, even a queue subscription fed inline otherwise."""
    delivery = Delivery()
    gate = threading.Event()
    holding = threading.Event()

    def barrier(item: Received) -> None:  # type: ignore[type-arg]
        holding.set()
        gate.wait(5)

    clock = Subscription(BASE, NS, QueuePolicy.LOSSLESS, callback=barrier)
    states = Subscription(JOINTS, NS, QueuePolicy.LATEST, depth=10)
    delivery.put(states, JOINTS, joints(0))
    assert states.received == 1 and delivery.delivered_inline == 1, "idle: a queue is fed inline"
    delivery.put(clock, BASE, base(1))
    assert holding.wait(5)
    delivery.put(states, JOINTS, joints(2))
    time.sleep(0.02)
    assert states.received == 1, "held behind the callback"
    gate.set()
    wait_idle(delivery)
    assert states.received == 2 and [r.message.header.seq for r in states.drain()] == [0, 2]  # type: ignore[attr-defined]
    delivery.close()
