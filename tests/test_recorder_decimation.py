"""Recorder decimation (--decimate KEY_EXPR=HZ) and the size report."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from mcap.reader import make_reader

from schemas.base import Header
from schemas.foxglove import CameraCalibration
from schemas.registry import topic
from services.recorder.decimation import Decimator, parse_decimation
from services.recorder.main import RecorderConfig
from services.recorder.size_report import SizeReport
from services.recorder.writer import McapRecording

NS = "surrogate"
INFO = topic("sim/camera/info").key(NS)
STATE = topic("sim/state").key(NS)
PERIOD_NS = 66_666_667  # 15 Hz


def test_keeps_the_first_message_of_each_slot_and_counts_the_rest() -> None:
    decimator = Decimator({"sim/camera/*": 5.0}, NS)
    kept = [i for i in range(30) if decimator.keep(INFO, i * PERIOD_NS)]
    assert kept == list(range(0, 30, 3))  # 15 Hz -> 5 Hz: every third frame, on fixed 200 ms slots
    assert decimator.skipped == {INFO: 20}
    assert all(decimator.keep(STATE, i) for i in range(5))  # keys no rule matches: everything


def test_keys_with_the_same_stamps_keep_the_same_instants_and_time_may_go_back() -> None:
    rgb, depth = topic("sim/camera/rgb").key(NS), topic("sim/camera/depth").key(NS)
    decimator = Decimator({"sim/camera/*": 2.0}, NS)
    stamps = [i * PERIOD_NS for i in range(20)]
    assert [s for s in stamps if decimator.keep(rgb, s)] == [s for s in stamps if decimator.keep(depth, s)]
    assert decimator.keep(rgb, 0)  # a replay loop: back to 0, kept, slots start again
    assert not decimator.keep(rgb, PERIOD_NS)


def test_first_matching_rule_applies() -> None:
    decimator = Decimator({"sim/camera/info": 1.0, "sim/**": 100.0}, NS)
    assert sum(decimator.keep(INFO, i * PERIOD_NS) for i in range(30)) == 2  # 2 s at 1 Hz


@pytest.mark.parametrize(
    ("pair", "reason"),
    [
        ("sim/camera/*", "is not KEY_EXPR=HZ"),
        ("sim/camera/*=0", "is not KEY_EXPR=HZ"),
        ("sim/camera/*=fast", "is not KEY_EXPR=HZ"),
        ("=5", "is not KEY_EXPR=HZ"),
        ("sim/camra/*=5", "'sim/camra/\\*' matches no key of the registry"),
    ],
)
def test_bad_rules_are_refused_naming_them(pair: str, reason: str) -> None:
    with pytest.raises(ValueError, match=reason):
        parse_decimation([pair])
    with pytest.raises(ValueError, match=reason):
        RecorderConfig(decimate=[pair])  # type: ignore[arg-type]


def test_rules_accept_placeholders_and_instances() -> None:
    assert parse_decimation(["cmd/joints/head=10", "truth/*=5", "sim/camera/*=5"]) == {
        "cmd/joints/head": 10.0,
        "truth/*": 5.0,
        "sim/camera/*": 5.0,
    }


def test_a_decimated_recording_holds_the_kept_messages_and_says_how_many_were_left_out(tmp_path: Path) -> None:
    out = tmp_path / "d.mcap"
    recording = McapRecording(out, NS, {}, decimator=Decimator({"sim/camera/info": 5.0}, NS))
    for i in range(15):
        header = Header(stamp_ns=i * PERIOD_NS, frame_id="head_camera_optical", seq=i)
        info = CameraCalibration(**CameraCalibration.stamp_fields(header), width=4, height=2, K=[1.0] * 9, P=[1.0] * 12)
        assert recording.write(INFO, info.model_dump_json().encode(), 1_000 + i)
    recording.close()
    with open(out, "rb") as stream:
        reader = make_reader(stream)
        stamps = [m.publish_time for _, _, m in reader.iter_messages()]
        summary = {m.name: m.metadata for m in reader.iter_metadata()}["surrogate.recording_summary"]
    assert stamps == [i * PERIOD_NS for i in (0, 3, 6, 9, 12)]
    assert json.loads(summary["decimated_per_key"]) == {INFO: 10} and summary["dropped"] == "0"
    assert recording.size_bytes == out.stat().st_size


def test_size_report_every_period() -> None:
    now = [0.0]
    report = SizeReport(60.0, monotonic=lambda: now[0])
    assert report.due(1_000_000) is None
    now[0] = 60.0
    assert report.due(90_000_000) == "recorded 90.0 MB in the last 60 s (1.50 MB/s, 90.0 MB/min); 90.0 MB in total"
    now[0] = 90.0
    assert report.due(100_000_000) is None
    now[0] = 120.0
    assert report.due(150_000_000) == "recorded 60.0 MB in the last 60 s (1.00 MB/s, 60.0 MB/min); 150.0 MB in total"
    assert report.final(150_000_000) == "150.0 MB in 120 s (1.25 MB/s, 75.0 MB/min)"
    never = SizeReport(0.0, monotonic=lambda: now[0])
    now[0] = 1e6
    assert never.due(1) is None
