"""kill -9 of the recorder: the file it leaves reads back (front to back, then recovered into a
complete file) to within one second of the kill, with no gap before that.

The kill comes at a point of the traffic, not of the wall clock: once the test's own subscriber
has seen KILL_AFTER of the publisher's messages (a fixed sleep killed before the traffic began
on a loaded machine, or after it had ended on a quiet one), and the publisher is shown to have
still been sending after it. The loss is then counted in the publisher's messages: every message
sent more than MAX_LOSS_S (twice the recorder's flush period) before the kill is on disk."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
from conftest import REPO, surrogate_command
from mcap.reader import make_reader
from wire_peers import KEYS, peer_command, read_jsonl

from schemas.base import Message
from schemas.registry import topic_for_key
from services.bus import open_bus
from services.config import BusConfig
from services.recorder.recover import ScanResult, iter_intact, recover
from services.replay.source import read_messages
from services.subscription import Received

FLUSH_PERIOD_S = 0.5
MAX_LOSS_S = 2 * FLUSH_PERIOD_S
"""The issue's bound: one second, the recorder's flush period with as much again for the message
to reach it and be written."""
COUNT = 1000
KILL_AFTER = 400
"""Messages of the 1000 (4 ms apart: ~1.6 s of the ~4 s of traffic) seen before the kill."""


@pytest.mark.slow
def test_kill_9_loses_at_most_one_second(router: BusConfig, bus_env: dict[str, str], tmp_path: Path) -> None:
    recording = tmp_path / "killed.mcap"
    seen = {"n": 0}

    def count(item: Received[Message]) -> None:
        seen["n"] += 1

    witness = open_bus(router)
    subs = [witness.subscribe(name, param, callback=count) for name, param in KEYS]
    with open(tmp_path / "recorder.log", "wb") as log:
        recorder = subprocess.Popen(
            surrogate_command("record", "--out", str(recording), "--flush-period-s", str(FLUSH_PERIOD_S)),
            cwd=REPO,
            env=bus_env,
            stdout=log,
            stderr=subprocess.STDOUT,
        )
        publisher = subprocess.Popen(
            peer_command(
                "publish",
                "--count",
                str(COUNT),
                "--period-s",
                "0.004",
                "--log",
                str(tmp_path / "sent.jsonl"),
                "--wait-for",
                "recorder",
            ),
            cwd=REPO,
            env=bus_env,
            stdout=log,
            stderr=subprocess.STDOUT,
        )
        try:
            deadline = time.monotonic() + 90
            while seen["n"] < KILL_AFTER:
                assert recorder.poll() is None and publisher.poll() is None, "recorder or publisher exited early"
                assert time.monotonic() < deadline, f"only {seen['n']} messages in 90 s"
                time.sleep(0.01)
            killed_ns = time.time_ns()
            os.kill(recorder.pid, signal.SIGKILL)
            recorder.wait(timeout=5)
            assert publisher.wait(timeout=30) == 0
        finally:
            for p in (recorder, publisher):
                if p.poll() is None:
                    p.kill()
            for sub in subs:
                sub.close()
            witness.close()

    # the cut file has no footer; the non-seeking scan reads every flushed chunk
    scan = ScanResult()
    data = [r for r in iter_intact(recording, scan) if type(r).__name__ == "Message"]
    assert not scan.complete and data, scan
    assert scan.last_log_time_ns is not None
    lost_s = (killed_ns - scan.last_log_time_ns) * 1e-9
    print(f"last message on disk {lost_s * 1e3:.0f} ms before the kill ({scan.messages} messages)")
    assert lost_s <= MAX_LOSS_S

    # everything sent more than a second before the kill is on disk; the traffic went on after it
    sent_log = read_jsonl(tmp_path / "sent.jsonl")
    assert any(int(s["send_ns"]) > killed_ns for s in sent_log), "the traffic had ended: the kill shows nothing"  # type: ignore[call-overload]
    before = [s for s in sent_log if int(s["send_ns"]) < killed_ns]  # type: ignore[call-overload]
    sent = [s for s in before if int(s["send_ns"]) < killed_ns - MAX_LOSS_S * 1e9]  # type: ignore[call-overload]
    assert sent, "the publisher sent nothing before the kill"
    on_disk = {(m.key, json.loads(m.data)["header"]["seq"]) for m in read_messages(recording) if "/diag/" not in m.key}
    lost = [s for s in before if (s["key"], s["seq"]) not in on_disk]
    print(f"{len(lost)} of the {len(before)} messages sent before the kill lost; {len(sent)} sent >1 s before it")
    assert {(s["key"], s["seq"]) for s in sent} <= on_disk

    # --recover turns it into a complete, seekable file with the same messages
    result = subprocess.run(
        surrogate_command("record", "--recover", str(recording)), cwd=REPO, capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 3, result.stderr  # recovered, but the cut lost the tail (as `mcap recover`)
    assert "was cut short" in result.stderr and "recovered" in result.stderr
    fixed = recording.with_name("killed.recovered.mcap")
    report = recover(recording, tmp_path / "again.mcap")
    assert report.messages == scan.messages and not report.was_complete
    with open(fixed, "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == scan.messages
        assert {m.name for m in reader.iter_metadata()} >= {"surrogate.recording", "surrogate.recovered"}
        for _, channel, message in reader.iter_messages():
            topic_for_key(channel.topic).model.model_validate_json(message.data)
