"""Delivery off the receive thread: arrival order across keys, latest samples superseded before
anyone decodes them, lossless backlogs bounded and counted, and nothing decoded that nobody reads."""

from __future__ import annotations

import threading
import time

from schemas.base import Header
from schemas.registry import QueuePolicy, key_for
from schemas.robot import BaseVelocity, JointState
from services.delivery import CALLBACK_BACKLOG, Delivery
from services.memory_bus import MemoryBus
from services.subscription import Subscription

NS = "surrogate"
JOINTS = key_for("sim/joint_states")
BASE = key_for("cmd/base_velocity")


def joints(i: int) -> bytes:
    return JointState(header=Header(stamp_ns=i, seq=i), name=["a"], position=[float(i)]).model_dump_json().encode()


def base(i: int) -> bytes:
    return BaseVelocity(header=Header(stamp_ns=i, seq=i), linear_mps=0.1, angular_radps=0.0).model_dump_json().encode()


def test_callbacks_of_different_keys_run_in_arrival_order_on_one_thread() -> None:
    delivery = Delivery(inline=False)  # the thread alone; tests/test_delivery_inline.py mixes both
    order: list[tuple[str, int]] = []
    threads: set[str] = set()

    def record(name: str):  # type: ignore[no-untyped-def]
        def on(item) -> None:  # type: ignore[no-untyped-def]
            order.append((name, item.message.header.seq))
            threads.add(threading.current_thread().name)

        return on

    a = Subscription(JOINTS, NS, QueuePolicy.LATEST, depth=1000, callback=record("joints"))
    b = Subscription(BASE, NS, QueuePolicy.LOSSLESS, callback=record("base"))
    for i in range(200):
        delivery.put(a, JOINTS, joints(i))
        delivery.put(b, BASE, base(i))
    delivery.close()
    assert order == [(name, i) for i in range(200) for name in ("joints", "base")]
    assert threads == {"delivery"} and threading.current_thread().name not in threads


def test_latest_samples_waiting_are_superseded_undecoded_and_lossless_ones_bounded() -> None:
    delivery = Delivery()
    gate = threading.Event()
    blocker = Subscription(BASE, NS, QueuePolicy.LOSSLESS, callback=lambda item: gate.wait(5))
    latest = Subscription(JOINTS, NS, QueuePolicy.LATEST, depth=1, callback=lambda item: None)
    bounded = Subscription(BASE, NS, QueuePolicy.LOSSLESS, depth=3, callback=lambda item: None)
    delivery.put(blocker, BASE, base(0))  # holds the delivery thread
    time.sleep(0.05)
    for i in range(20):
        delivery.put(latest, JOINTS, b"{not even json" if i < 20 - CALLBACK_BACKLOG else joints(i))
        delivery.put(bounded, BASE, base(i))
    gate.set()
    delivery.close()
    assert latest.dropped[JOINTS] == 20 - CALLBACK_BACKLOG and latest.rejected == {}, "superseded: never decoded"
    assert latest.received == CALLBACK_BACKLOG
    assert bounded.received == 3 and bounded.dropped[BASE] == 17


def test_a_queue_subscription_decodes_only_what_is_read() -> None:
    bus = MemoryBus()
    sub = bus.subscribe("sim/joint_states", depth=1)
    for _ in range(50):
        bus.put_raw(JOINTS, b"{broken")  # replaced unread: never decoded, so never counted as rejected
    bus.put_raw(JOINTS, joints(7))
    assert sub.received == 51 and sub.rejected == {} and sub.dropped[JOINTS] == 50
    item = sub.latest()
    assert item is not None and item.message.header.seq == 7  # type: ignore[attr-defined]
    assert [r.message.header.seq for r in sub.drain()] == [7]  # type: ignore[attr-defined]
    bus.put_raw(JOINTS, b"{broken")
    assert sub.latest() is None and sub.drain() == [] and sub.rejected[JOINTS] == 1, "a bad sample counted once"
