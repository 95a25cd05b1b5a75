"""The bus without the network: codec, subscription queues and counters, key matching, and the
in-memory bus's pub/sub, liveliness and query/reply."""

from __future__ import annotations

import logging
import threading

import pytest

from schemas.base import Header, Message
from schemas.foxglove import CompressedImage
from schemas.registry import QueuePolicy, key_for, topic
from schemas.robot import BaseVelocity, Clock, JointCommand, JointState
from services.codec import DecodeError, EncodeError, decode, encode
from services.memory_bus import MemoryBus, MemoryNetwork, key_matches
from services.subscription import Subscription

NS = "surrogate"
JOINTS = key_for("sim/joint_states")
BASE = key_for("cmd/base_velocity")


def joints(i: int) -> bytes:
    return JointState(header=Header(stamp_ns=i, seq=i), name=["a"], position=[float(i)]).model_dump_json().encode()


def base(i: int) -> bytes:
    return BaseVelocity(header=Header(stamp_ns=i, seq=i), linear_mps=0.1, angular_radps=0.0).model_dump_json().encode()


@pytest.mark.parametrize(
    ("expr", "key", "expected"),
    [
        ("a/b/c", "a/b/c", True),
        ("a/b/c", "a/b", False),
        ("a/*/c", "a/x/c", True),
        ("a/*/c", "a/x/y/c", False),
        ("a/*", "a", False),
        ("a/**", "a/x/y/z", True),
        ("a/**", "a", True),
        ("a/**/z", "a/z", True),
        ("a/**/z", "a/x/y/z", True),
        ("a/**/z", "a/x/y", False),
        ("**", "anything/at/all", True),
        ("b/**", "a/b", False),
    ],
)
def test_key_matches_follows_zenoh_wildcards(expr: str, key: str, expected: bool) -> None:
    assert key_matches(expr, key) is expected


def test_encode_checks_type_and_size_and_decode_round_trips() -> None:
    t = topic("sim/joint_states")
    message = JointState(header=Header(stamp_ns=5), name=["a"], position=[1.0])
    payload = encode(t, JOINTS, message)
    assert decode(JOINTS, payload, NS).message == message
    with pytest.raises(EncodeError, match="expected JointState, got Clock"):
        encode(t, JOINTS, Clock(header=Header(stamp_ns=1)))
    big = JointState(header=Header(stamp_ns=5), name=["a"] * 200_000, position=[0.0] * 200_000)
    with pytest.raises(EncodeError, match="exceeds the limit"):
        encode(t, JOINTS, big)
    decoded = decode(
        key_for("cmd/joints/{group}", param="head"),
        JointCommand(header=Header(stamp_ns=1), group="head", name=["n"], position=[0.0]).model_dump_json().encode(),
        NS,
    )
    assert decoded.param == "head" and decoded.topic.name == "cmd/joints/{group}"


def test_decode_still_runs_the_models_checks_and_encode_writes_what_model_dump_json_writes() -> None:
    """The codec calls pydantic's validator directly (no wrapper): every check of the model still
    runs, its own validators too; and it writes what ``model_dump_json`` writes."""
    image_key = key_for("sim/camera/rgb")
    image = CompressedImage(  # sim/camera/rgb's type since the camera compresses its frames
        **CompressedImage.stamp_fields(Header(stamp_ns=3, frame_id="camera_optical")),
        format="jpeg",
        data=bytes(range(6)),
    )
    state = JointState(header=Header(stamp_ns=5), name=["a", "b"], position=[0.1, -2.5e-7], velocity=[1.0, 2.0])
    for t, key, message in ((topic("sim/camera/rgb"), image_key, image), (topic("sim/joint_states"), JOINTS, state)):
        payload = encode(t, key, message)
        assert payload == message.model_dump_json().encode()
        assert decode(key, payload, NS).message == message
    skewed = image.model_dump_json().replace('"stamp_ns":3', '"stamp_ns":4').encode()  # the model's own validator
    with pytest.raises(DecodeError, match=r"disagrees with header\.stamp_ns"):
        decode(image_key, skewed, NS)
    with pytest.raises(DecodeError, match="names but"):
        decode(JOINTS, b'{"header": {"stamp_ns": 1}, "name": ["a"], "position": []}', NS)


@pytest.mark.parametrize(
    ("key", "payload", "kind", "reason"),
    [
        (f"{NS}/no/such", b"{}", "unknown_key", "matches no registered topic"),
        (f"{NS}/cmd/joints/tail", b"{}", "unknown_key", "matches no registered topic"),  # not one of the groups
        ("other/sim/joint_states", b"{}", "unknown_key", "not in namespace"),
        (JOINTS, b"{", "json_invalid", "Invalid JSON"),
        (JOINTS, b'{"header": {"stamp_ns": 1}, "name": ["a"]}', "missing", "position: Field required"),
        (
            BASE,
            b'{"header": {"stamp_ns": 1}, "linear_mps": Infinity, "angular_radps": 0}',
            "finite_number",
            "finite number",
        ),
        (BASE, b'{"header": {"stamp_ns": 1}, "linear_mps": "fast", "angular_radps": 0}', "float_parsing", "linear_mps"),
        (JOINTS, b" " * (1 << 21), "too_large", "exceeds the limit of 1048576"),
    ],
)
def test_decode_names_key_kind_and_reason(key: str, payload: bytes, kind: str, reason: str) -> None:
    with pytest.raises(DecodeError) as caught:
        decode(key, payload, NS)
    assert caught.value.key == key and caught.value.kind == kind and reason in caught.value.reason
    assert str(caught.value).startswith(f"{key}: ")


def test_latest_queue_keeps_the_newest_sample() -> None:
    sub: Subscription[Message] = Subscription(JOINTS, NS, QueuePolicy.LATEST, depth=2)
    for i in range(5):
        sub.feed(JOINTS, joints(i))
    assert [r.message.header.seq for r in sub.drain()] == [3, 4]  # type: ignore[attr-defined]
    assert sub.dropped[JOINTS] == 3 and sub.received == 5
    assert sub.latest() is not None and sub.latest().message.header.seq == 4  # type: ignore[union-attr]
    assert sub.recv(timeout=0.01) is None


def test_lossless_overflow_is_counted_and_logged(caplog: pytest.LogCaptureFixture) -> None:
    bus = MemoryBus()
    sub = bus.subscribe("cmd/base_velocity", depth=3)
    assert sub.policy is QueuePolicy.LOSSLESS
    with caplog.at_level(logging.ERROR, logger="surrogate.bus"):
        for i in range(5):
            bus.put_raw(BASE, base(i))
    assert [r.message.header.seq for r in sub.drain()] == [0, 1, 2]  # type: ignore[attr-defined]  # oldest kept, newest dropped
    assert bus.counters() == ({}, {BASE: 2})
    assert any("full" in r.message and BASE in r.message for r in caplog.records)
    # a latest-only subscription replacing samples is expected, not a drop worth reporting
    latest = bus.subscribe("sim/joint_states")
    for i in range(3):
        bus.put_raw(JOINTS, joints(i))
    assert latest.dropped[JOINTS] == 2 and bus.counters()[1] == {BASE: 2}


def test_rejected_samples_are_counted_with_key_and_reason_and_never_delivered(caplog: pytest.LogCaptureFixture) -> None:
    bus = MemoryBus()
    got: list[int] = []
    bus.subscribe("cmd/base_velocity", callback=lambda r: got.append(r.message.header.seq))  # type: ignore[attr-defined]
    with caplog.at_level(logging.WARNING, logger="surrogate.bus"):
        bus.put_raw(BASE, b"{oops")
        bus.put_raw(BASE, b'{"header": {"stamp_ns": 1}, "linear_mps": NaN, "angular_radps": 0}')
        bus.put_raw(BASE, b"{oops again")  # same kind on the same key within 5 s: counted, not logged again
        bus.put_raw(BASE, base(7))
    assert got == [7]
    assert bus.counters() == ({BASE: 3}, {})
    lines = [r.getMessage() for r in caplog.records]
    assert len(lines) == 2
    assert f"rejected message on {BASE}: invalid BaseVelocity: <root>: Invalid JSON" in lines[0]
    assert "linear_mps: Input should be a finite number" in lines[1]


def test_a_failing_callback_does_not_stop_the_subscription(caplog: pytest.LogCaptureFixture) -> None:
    bus = MemoryBus()
    got: list[int] = []

    def callback(item) -> None:  # type: ignore[no-untyped-def]
        if item.message.header.seq == 0:
            raise RuntimeError("consumer bug")
        got.append(item.message.header.seq)

    bus.subscribe("sim/joint_states", callback=callback)
    with caplog.at_level(logging.ERROR, logger="surrogate.bus"):
        for i in range(3):
            bus.put_raw(JOINTS, joints(i))
    assert got == [1, 2] and "callback" in caplog.text


def test_memory_bus_pub_sub_across_buses_with_placeholders() -> None:
    network = MemoryNetwork()
    a, b = MemoryBus(network), MemoryBus(network, role="evaluator")  # b's raw ** would see truth/*
    sub = b.subscribe("cmd/joints/{group}")
    other_ns = MemoryBus(network, namespace="robot2").subscribe("cmd/joints/{group}")
    pub = a.publisher("cmd/joints/{group}", "head")
    for i in range(3):
        pub.publish(JointCommand(header=pub.header(i), group="head", name=["n"], position=[0.1 * i]))
    items = sub.drain()
    assert [(r.param, r.message.header.seq) for r in items] == [("head", 0), ("head", 1), ("head", 2)]  # type: ignore[attr-defined]
    assert other_ns.drain() == [] and pub.published == 3
    raw: list[tuple[str, bytes]] = []
    cancel = b.subscribe_raw("**", lambda k, p: raw.append((k, p)))
    a.put_raw(JOINTS, b"anything")
    cancel()
    a.put_raw(JOINTS, b"after cancel")
    assert raw == [(JOINTS, b"anything")]


def test_memory_bus_liveliness_and_query_reply() -> None:
    network = MemoryNetwork()
    a, b = MemoryBus(network), MemoryBus(network)
    events: list[tuple[str, bool]] = []
    undeclare = a.declare_alive("sim")
    b.watch_liveliness(lambda s, alive: events.append((s, alive)))
    assert events == [("sim", True)] and b.alive_services() == {"sim"}
    undeclare()
    undeclare()  # idempotent
    assert events == [("sim", True), ("sim", False)] and b.alive_services() == set()
    a.serve("echo", lambda req: req[::-1])
    assert b.request("echo", b"abc") == b"cba"
    with pytest.raises(TimeoutError, match="srv/nobody"):
        b.request("nobody")


def test_publisher_numbers_headers_from_any_thread() -> None:
    pub = MemoryBus().publisher("sim/joint_states")
    seqs: list[int] = []
    lock = threading.Lock()

    def take() -> None:
        for _ in range(100):
            seq = pub.header(0).seq
            with lock:
                seqs.append(seq)

    threads = [threading.Thread(target=take) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sorted(seqs) == list(range(400))
