"""Pure parts of the Foxglove bridge: the per-key slots between bus and server, the stamp read
from a payload (validated or not), bad payloads named with their reason; and the niceness the
bridge gives its threads."""

from __future__ import annotations

import os
import subprocess
import sys
import threading

import pytest
from conftest import REPO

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


def test_a_take_waits_the_settle_time_and_batches_what_arrives_meanwhile() -> None:
    slots = LatestSlots(lambda key: 8)
    slots.put("state", b"first")
    later = threading.Timer(0.02, slots.put, ("state", b"second"))
    later.start()
    taken = slots.take(timeout_s=1.0, settle_s=0.3)  # generous: the machine may be loaded
    later.join()
    assert [s.payload for s in taken] == [b"first", b"second"]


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


def test_every_thread_of_the_bridge_is_niced_and_later_threads_inherit_it() -> None:
    """In a child process (niceness cannot be taken back): threads started before and after."""
    script = """
import os, threading
from services.foxglove.main import lower_priority
before = threading.Event(); stop = threading.Event()
early = threading.Thread(target=lambda: (before.set(), stop.wait()), daemon=True); early.start(); before.wait()
base = os.getpriority(os.PRIO_PROCESS, 0)
lower_priority(7)
late = []
t = threading.Thread(target=lambda: late.append(os.getpriority(os.PRIO_PROCESS, 0))); t.start(); t.join()
def niceness(tid):  # a joined thread's task can linger in the listing a moment after it ended
    try:
        return os.getpriority(os.PRIO_PROCESS, tid) - base
    except ProcessLookupError:
        return None
tids = [int(t) for t in os.listdir("/proc/self/task")]
print(base, sorted({n for n in map(niceness, tids) if n is not None}), late[0] - base)
"""
    out = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        check=True,
        cwd=REPO,
        env={**os.environ, "PYTHONPATH": str(REPO)},
    ).stdout.split(maxsplit=1)
    base = int(out[0])
    expected = min(7, 19 - base)
    assert out[1].strip() == f"[{expected}] {expected}", out
