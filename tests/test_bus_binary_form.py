"""The binary form (``services.binary_form``), over a real router and on the in-memory bus: a
typed ``CompressedImage`` travels as its bytes (payload) and the JSON of the rest (attachment),
the standard base64 JSON form still decodes to the same model, raw subscribers get the standard JSON byte for
byte, the split form is there for who asks, and a malformed sample is a counted error that leaves
the subscriber running; the recorder writes the standard JSON of frames sent in the binary form."""

from __future__ import annotations

import signal
import subprocess
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from conftest import REPO, surrogate_command
from mcap.reader import make_reader

from schemas.base import Header
from schemas.foxglove import CompressedImage
from schemas.registry import key_for
from schemas.robot import JointState
from services.binary_form import BinaryField, BinaryFormError, binary_encoding, standard_json
from services.bus import open_bus
from services.bus_api import Bus
from services.codec import DecodeError, decode, encode_parts
from services.config import BusConfig
from services.memory_bus import MemoryBus, MemoryNetwork

RGB = "sim/camera/rgb"
NS = "surrogate"
PIXELS = bytes(range(256)) * 301 + b"\xfb\xff"  # 77,058 bytes: base64 of it needs padding and both URL-safe symbols


def frame(seq: int, data: bytes = PIXELS) -> CompressedImage:
    header = Header(stamp_ns=1_000 + seq, frame_id="head_camera_optical", seq=seq)
    return CompressedImage(**CompressedImage.stamp_fields(header), format="jpeg", data=data)


def wait_for(condition: Callable[[], bool], timeout_s: float = 5.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.01)
    return condition()


def test_the_binary_form_puts_back_the_standard_json_byte_for_byte() -> None:
    message = frame(3)
    json_part, binary = encode_parts(_topic(), key_for(RGB), message)
    assert binary == BinaryField("data", PIXELS)
    assert b'"data"' not in json_part and len(json_part) < 200
    standard = message.model_dump_json().encode()
    assert standard_json(PIXELS, json_part, binary_encoding("data")) == standard
    assert standard_json(standard, b"ignored", "application/json") == standard  # not the binary form
    assert standard_json(b"\x00", b"{ } ", binary_encoding("data")) == b'{"data":"AA=="}'
    with pytest.raises(BinaryFormError, match="there is none"):
        standard_json(PIXELS, None, binary_encoding("data"))
    with pytest.raises(BinaryFormError, match="not a JSON object"):
        standard_json(b"x", b"[1, 2]", binary_encoding("data"))
    assert decode(key_for(RGB), json_part, NS, binary).message == message
    assert decode(key_for(RGB), standard, NS).message == message


def test_decode_names_what_is_wrong_with_a_binary_form_sample() -> None:
    json_part, binary = encode_parts(_topic(), key_for(RGB), frame(1))
    assert binary is not None
    cases = {
        "json_missing": (b"", binary),
        "binary_field": (json_part, BinaryField("pixels", PIXELS)),
        "binary_duplicate": (frame(1).model_dump_json().encode(), binary),
        "json_invalid": (b"{not json", binary),
        "missing": (b'{"format": "jpeg"}', binary),
        "too_large": (json_part, BinaryField("data", b"x" * (_topic().max_payload_bytes * 3 // 4 + 1))),
    }
    for kind, (body, att) in cases.items():
        with pytest.raises(DecodeError) as caught:
            decode(key_for(RGB), body, NS, att)
        assert caught.value.kind == kind, (kind, caught.value.reason)
        assert RGB in str(caught.value)


def _topic():  # type: ignore[no-untyped-def]
    from schemas.registry import topic

    return topic(RGB)


@pytest.fixture(params=["zenoh", "memory"])
def two_buses(request: pytest.FixtureRequest) -> Iterator[tuple[Bus, Bus]]:
    """A publishing and a subscribing bus: two sessions on a real router, or one memory network."""
    if request.param == "memory":
        network = MemoryNetwork()
        with MemoryBus(network, role="evaluator") as a, MemoryBus(network, role="evaluator") as b:
            yield a, b
        return
    router: BusConfig = request.getfixturevalue("router")
    with open_bus(router) as a, open_bus(router) as b:
        yield a, b


def test_both_forms_give_equal_models_and_raw_subscribers_the_standard_json(two_buses: tuple[Bus, Bus]) -> None:
    a, b = two_buses
    typed = b.subscribe(RGB, depth=10)
    raw: list[tuple[str, bytes]] = []
    split: list[tuple[str, bytes, bytes | None, str]] = []
    b.subscribe_raw("sim/**", lambda key, payload: raw.append((key, payload)))
    b.subscribe_raw_split("sim/**", lambda *sample: split.append(sample))
    joints = b.subscribe("sim/joint_states", depth=10)
    time.sleep(0.3)  # let the subscriptions reach the router
    publisher = a.publisher(RGB)
    attached, base64_form = frame(1), frame(2, PIXELS[:-1])
    publisher.publish(attached)
    a.put_raw(key_for(RGB), base64_form.model_dump_json().encode())  # a replay, another language
    state = JointState(header=Header(stamp_ns=5), name=["neck_yaw"], position=[0.25])
    a.publisher("sim/joint_states").publish(state)
    assert wait_for(lambda: typed.received == 2 and len(raw) == 3 and len(split) == 3)
    assert [item.message for item in typed.drain()] == [attached, base64_form]
    assert [item.message for item in joints.drain()] == [state]
    standard = [m.model_dump_json().encode() for m in (attached, base64_form, state)]
    # frames go at a lower priority than joint states (services.bus.publisher_qos): order per key
    assert [p for k, p in raw if k == key_for(RGB)] == standard[:2]
    assert [p for k, p in raw if k != key_for(RGB)] == standard[2:]
    split = [sample for sample in split if sample[0] == key_for(RGB)]
    key, payload, attachment, encoding = split[0]
    assert (key, payload, encoding) == (key_for(RGB), PIXELS, "application/json;binary-payload=data")
    assert attachment is not None and b'"data"' not in attachment
    assert standard_json(payload, attachment, encoding) == standard[0]
    assert split[1][1] == standard[1] and split[1][2] is None  # the standard form, as it travelled
    assert b.counters() == ({}, {}) and b.raw_rejected == {}


def test_a_malformed_binary_form_sample_is_counted_and_the_subscribers_survive(
    two_buses: tuple[Bus, Bus],
) -> None:
    a, b = two_buses
    typed = b.subscribe(RGB, depth=10)
    raw: list[bytes] = []
    b.subscribe_raw(RGB, lambda key, payload: raw.append(payload))
    time.sleep(0.3)
    key = key_for(RGB)
    json_part, binary = encode_parts(_topic(), key, frame(1))
    assert binary is not None
    a.put_binary(key, b"", binary)  # the encoding says the JSON is in an attachment it lacks
    a.put_binary(key, json_part, BinaryField("pixels", PIXELS))  # not the model's binary field
    a.put_binary(key, b"{broken", binary)
    a.put_binary(key, frame(1).model_dump_json().encode(), binary)  # data in the JSON and the payload
    good = frame(9)
    a.publisher(RGB).publish(good)
    assert wait_for(lambda: typed.received == 5 and len(raw) == 3)
    assert [item.message for item in typed.drain()] == [good]
    assert b.counters()[0] == {key: 4}
    # the raw side cannot splice the first and third; the others are spliced as they say
    assert b.raw_rejected == {key: 2}
    assert raw[-1] == good.model_dump_json().encode()
    assert b'"pixels":' in raw[0]


def test_the_recorder_writes_the_standard_json_of_frames_sent_in_the_binary_form(
    tmp_path: Path, router: BusConfig, bus_env: dict[str, str]
) -> None:
    out = tmp_path / "frames.mcap"
    recorder = subprocess.Popen(
        surrogate_command("record", "--out", str(out)), cwd=REPO, env=bus_env, stderr=subprocess.PIPE, text=True
    )
    sent = [frame(i, PIXELS[: len(PIXELS) - i]) for i in range(3)]  # three base64 paddings
    try:
        with open_bus(BusConfig(connect=router.connect, block_latest=True)) as bus:
            deadline = time.monotonic() + 20
            while "recorder" not in bus.alive_services(timeout=0.5):
                assert time.monotonic() < deadline and recorder.poll() is None, "the recorder did not come up"
            publisher = bus.publisher(RGB)
            for message in sent:
                publisher.publish(message)
            time.sleep(1.5)  # the recorder flushes every 0.5 s
        recorder.send_signal(signal.SIGINT)
        _, stderr = recorder.communicate(timeout=60)
    finally:
        if recorder.poll() is None:
            recorder.kill()
            recorder.wait()
    assert recorder.returncode == 0, stderr
    with open(out, "rb") as stream:
        recorded = [
            (schema.name if schema else "", message.data)
            for schema, channel, message in make_reader(stream).iter_messages()
            if channel.topic == key_for(RGB)
        ]
    assert recorded == [("foxglove.CompressedImage", m.model_dump_json().encode()) for m in sent]
