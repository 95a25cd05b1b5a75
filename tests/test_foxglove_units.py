"""Pure parts of the Foxglove bridge: the per-key slots between bus and server, the stamp read
from a payload (validated or not), and bad payloads named with their reason."""

from __future__ import annotations

import pytest

from schemas.base import Header
from schemas.registry import topic
from schemas.robot import JointState
from services.foxglove.channels import PayloadError, stamp_ns
from services.foxglove.latest import LatestSlots

NS = "surrogate"
JOINTS = topic("sim/joint_states").key(NS)


def test_each_key_keeps_its_newest_samples_and_counts_what_it_replaced() -> None:
    slots = LatestSlots(lambda key: 1 if key == "image" else 3)
    for i in range(5):
        slots.put("image", b"frame%d" % i)
        slots.put("state", b"state%d" % i)
    taken = slots.take(timeout_s=0.1)
    assert [s.payload for s in taken if s.key == "image"] == [b"frame4"]
    assert [s.payload for s in taken if s.key == "state"] == [b"state2", b"state3", b"state4"]
    assert slots.dropped == {"image": 4, "state": 2}
    assert slots.take(timeout_s=0.01) == []
    slots.put("state", b"late")
    slots.forget("state")
    assert [s.payload for s in slots.take(timeout_s=0.1)] == []


def test_the_stamp_is_read_from_the_header_with_or_without_validation() -> None:
    message = JointState(header=Header(stamp_ns=123_456_789, frame_id="base", seq=4), name=["a"], position=[0.5])
    payload = message.model_dump_json().encode()
    assert stamp_ns(JOINTS, payload, validate=True, namespace=NS) == 123_456_789
    assert stamp_ns(JOINTS, payload, validate=False, namespace=NS) == 123_456_789
    reordered = b'{"name": ["a"], "position": [0.5], "header": {"seq": 1, "stamp_ns": 42, "frame_id": ""}}'
    assert stamp_ns(JOINTS, reordered, validate=False, namespace=NS) == 42


@pytest.mark.parametrize(
    ("payload", "validate", "reason"),
    [
        (b'{"header": "x"}', True, "invalid JointState"),
        (b"not json", False, "not a JSON object with header.stamp_ns"),
        (b'{"no_header": 1}', False, "not a JSON object with header.stamp_ns"),
    ],
)
def test_a_bad_payload_is_refused_with_its_reason(payload: bytes, validate: bool, reason: str) -> None:
    with pytest.raises(PayloadError, match=reason) as caught:
        stamp_ns(JOINTS, payload, validate=validate, namespace=NS)
    assert caught.value.key == JOINTS
