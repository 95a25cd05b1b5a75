"""The Zenoh bus over a real router on loopback: typed and raw pub/sub across two sessions,
liveliness appearing and disappearing, query/reply, and a clear error without a router."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import pytest
from conftest import free_port

from schemas.registry import key_for
from schemas.robot import JointCommand, JointState
from services.bus import open_bus
from services.bus_api import BusError
from services.config import BusConfig


def wait_for(condition: Callable[[], bool], timeout_s: float = 5.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.01)
    return condition()


def test_typed_and_raw_pub_sub_across_sessions(router: BusConfig) -> None:
    with open_bus(router) as a, open_bus(router) as b:
        typed = b.subscribe("cmd/joints/{group}", depth=1000)
        raw: list[tuple[str, bytes]] = []
        cancel = b.subscribe_raw("sim/**", lambda k, p: raw.append((k, p)))
        time.sleep(0.3)  # let the subscriptions reach the router
        head = a.publisher("cmd/joints/{group}", "head")
        joints = a.publisher("sim/joint_states")
        sent = []
        for i in range(200):
            head.publish(JointCommand(header=head.header(i), group="head", name=["neck_yaw"], position=[0.001 * i]))
            message = JointState(header=joints.header(i), name=["a"], position=[float(i)])
            joints.publish(message)
            sent.append((joints.key, message.model_dump_json().encode()))
            time.sleep(0.001)  # a 1 kHz stream: latest keys drop, by design, when a burst outruns the link
        assert wait_for(lambda: typed.received == 200 and len(raw) == 200), (typed.received, len(raw))
        items = typed.drain()
        assert [r.message.header.seq for r in items] == list(range(200))  # type: ignore[attr-defined]
        assert {r.param for r in items} == {"head"} and {r.key for r in items} == {
            key_for("cmd/joints/{group}", param="head")
        }
        assert raw == sent, "raw subscribers get the published bytes, in order"
        cancel()
        a.put_raw(key_for("sim/joint_states"), b"after cancel")
        time.sleep(0.2)
        assert len(raw) == 200
        # a bad sample is counted on the receiving side when it is consumed (decoded), not fatal
        a.put_raw(key_for("cmd/joints/{group}", param="head"), b"{broken")
        assert wait_for(lambda: typed.received == 201)
        assert b.counters()[0] == {} and typed.drain() == []
        assert b.counters()[0] == {key_for("cmd/joints/{group}", param="head"): 1}


def test_liveliness_appears_and_disappears(router: BusConfig) -> None:
    with open_bus(router) as watcher, open_bus(router) as service:
        events: list[tuple[str, bool]] = []
        lock = threading.Lock()

        def on_change(name: str, alive: bool) -> None:
            with lock:
                events.append((name, alive))

        watcher.watch_liveliness(on_change)
        undeclare = service.declare_alive("test_service")
        assert wait_for(lambda: ("test_service", True) in events)
        assert "test_service" in watcher.alive_services()
        undeclare()
        assert wait_for(lambda: ("test_service", False) in events)
        assert "test_service" not in watcher.alive_services()
        # a session that goes away takes its token with it
        other = open_bus(router)
        other.declare_alive("short_lived")
        assert wait_for(lambda: ("short_lived", True) in events)
        other.close()
        assert wait_for(lambda: ("short_lived", False) in events)


def test_query_reply_errors_and_timeouts(router: BusConfig) -> None:
    with open_bus(router) as server, open_bus(router) as client:

        def handler(request: bytes) -> bytes:
            if request == b"fail":
                raise ValueError("no such snapshot")
            return request.upper()

        server.serve("echo", handler)
        time.sleep(0.3)
        assert client.request("echo", b"hello", timeout=5) == b"HELLO"
        with pytest.raises(RuntimeError, match="ValueError: no such snapshot"):
            client.request("echo", b"fail", timeout=5)
        with pytest.raises(TimeoutError, match="srv/nobody"):
            client.request("nobody", timeout=0.5)


def test_no_router_is_a_clear_bus_error() -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    with pytest.raises(BusError) as caught:
        open_bus(BusConfig(connect=(endpoint,), wait_for_router_s=1.0))
    assert endpoint in str(caught.value) and "surrogate router" in str(caught.value)


def test_bare_zenoh_reference_sees_the_bus_bytes_and_is_seen_by_it(router: BusConfig) -> None:
    """The benchmark's reference path talks to the same router with the same client settings."""
    from services.bus import BareZenoh

    bare = BareZenoh(router)
    try:
        with open_bus(router) as bus:
            got: list[bytes] = []
            bare.subscribe(key_for("sim/joint_states"), got.append)
            typed = bus.subscribe("sim/joint_states", depth=100)
            time.sleep(0.3)
            joints = bus.publisher("sim/joint_states")
            message = JointState(header=joints.header(7), name=["a"], position=[1.5])
            joints.publish(message)
            assert wait_for(lambda: len(got) == 1)
            assert got == [message.model_dump_json().encode()]
            put = bare.publisher(key_for("sim/joint_states"), express=True)
            put(got[0])
            assert wait_for(lambda: typed.received == 2)
            assert [r.message for r in typed.drain()] == [message, message]
    finally:
        bare.close()
