"""Binary fields as the Zenoh attachment (``services.attachment``), over a real router and on the
in-memory bus: a typed ``CompressedImage`` travels as JSON plus its bytes beside, the standard
base64 JSON form still decodes to the same model, raw subscribers get the standard JSON byte for
byte, the split form is there for who asks, and a malformed sample is a counted error that leaves
the subscriber running; the recorder writes the standard JSON of frames sent as attachments."""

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
from services.attachment import Attachment, AttachmentError, attachment_encoding, standard_json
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


def test_the_attachment_form_puts_back_the_standard_json_byte_for_byte() -> None:
    message = frame(3)
    payload, attachment = encode_parts(_topic(), key_for(RGB), message)
    assert attachment == Attachment("data", PIXELS)
    assert b'"data"' not in payload and len(payload) < 200
    standard = message.model_dump_json().encode()
    assert standard_json(payload, attachment.data, attachment_encoding("data")) == standard
    assert standard_json(standard, b"ignored", "application/json") == standard  # not the attachment form
    assert standard_json(b"{ } ", b"\x00", attachment_encoding("data")) == b'{"data":"AA=="}'
    with pytest.raises(AttachmentError, match="has none"):
        standard_json(payload, None, attachment_encoding("data"))
    with pytest.raises(AttachmentError, match="not a JSON object"):
        standard_json(b"[1, 2]", b"x", attachment_encoding("data"))
    assert decode(key_for(RGB), payload, NS, attachment).message == message
    assert decode(key_for(RGB), standard, NS).message == message


def test_decode_names_what_is_wrong_with_an_attachment_form_sample() -> None:
    payload, attachment = encode_parts(_topic(), key_for(RGB), frame(1))
    assert attachment is not None
    cases = {
        "attachment_missing": (payload, Attachment("data", None)),
        "attachment_field": (payload, Attachment("pixels", PIXELS)),
        "attachment_duplicate": (frame(1).model_dump_json().encode(), attachment),
        "json_invalid": (b"{not json", attachment),
        "missing": (b'{"format": "jpeg"}', attachment),
        "too_large": (payload, Attachment("data", b"x" * (_topic().max_payload_bytes * 3 // 4 + 1))),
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
    key, payload, data, encoding = split[0]
    assert (key, data, encoding) == (key_for(RGB), PIXELS, "application/json;attachment=data")
    assert b'"data"' not in payload and standard_json(payload, data, encoding) == standard[0]
    assert split[1][1] == standard[1] and split[1][2] is None  # the standard form, as it travelled
    assert b.counters() == ({}, {}) and b.raw_rejected == {}


def test_a_malformed_attachment_form_sample_is_counted_and_the_subscribers_survive(
    two_buses: tuple[Bus, Bus],
) -> None:
    a, b = two_buses
    typed = b.subscribe(RGB, depth=10)
    raw: list[bytes] = []
    b.subscribe_raw(RGB, lambda key, payload: raw.append(payload))
    time.sleep(0.3)
    key = key_for(RGB)
    payload, attachment = encode_parts(_topic(), key, frame(1))
    assert attachment is not None
    a.put_attached(key, payload, Attachment("data", None))  # the encoding names an attachment it lacks
    a.put_attached(key, payload, Attachment("pixels", PIXELS))  # not the model's binary field
    a.put_attached(key, b"{broken", attachment)
    good = frame(9)
    a.publisher(RGB).publish(good)
    assert wait_for(lambda: typed.received == 4 and len(raw) == 2)
    assert [item.message for item in typed.drain()] == [good]
    assert b.counters()[0] == {key: 3}
    assert sorted(typed.rejected.items()) == [(key, 3)]
    # the raw side cannot splice the first and third; the second one is spliced as it says
    assert b.raw_rejected == {key: 2}
    assert raw[-1] == good.model_dump_json().encode()
    assert b'"pixels":' in raw[0]


def test_the_recorder_writes_the_standard_json_of_frames_sent_as_attachments(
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
