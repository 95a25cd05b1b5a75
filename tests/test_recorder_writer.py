"""The recorder's pure modules: MCAP write → read gives back every sample, with schemas,
timestamps, invalid samples, metadata, splitting, periodic flushes and recovery of cut files."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import pytest
from mcap.reader import make_reader

from schemas.base import Header, Message
from schemas.foxglove import CompressedImage
from schemas.registry import key_for
from schemas.robot import Clock, JointState
from services.memory_bus import MemoryBus
from services.recorder.channels import json_schema_bytes
from services.recorder.file_check import NotARecording
from services.recorder.main import RecorderConfig, run
from services.recorder.metadata import METADATA_NAME, load_metadata_file, parse_pairs, registry_version
from services.recorder.recover import ScanResult, iter_intact, recover
from services.recorder.writer import McapRecording, WriterSettings, part_path

NS = "surrogate"
JOINTS = key_for("sim/joint_states")
CAMERA = key_for("sim/camera/rgb")


def joint_state(i: int) -> bytes:
    return (
        JointState(header=Header(stamp_ns=1_000 + i, seq=i), name=["a"], position=[0.1 * i]).model_dump_json().encode()
    )


def image(i: int) -> bytes:
    header = Header(stamp_ns=7_000 + i, frame_id="camera_optical", seq=i)
    return (
        CompressedImage(**CompressedImage.stamp_fields(header), format="jpeg", data=bytes(range(24)))
        .model_dump_json()
        .encode()
    )


def read_all(path: Path) -> tuple[list[tuple[str, str, int, int, int, bytes]], dict[str, dict[str, str]]]:
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        messages = [
            (c.topic, s.name if s else "", m.log_time, m.publish_time, m.sequence, m.data)
            for s, c, m in reader.iter_messages(log_time_order=False)
        ]
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    return messages, metadata


def test_every_sample_comes_back_with_schema_and_times(tmp_path: Path) -> None:
    out = tmp_path / "r.mcap"
    rec = McapRecording(out, NS, {"seed": "7"})
    samples = [(JOINTS, joint_state(i), 10_000 + 2 * i) for i in range(50)] + [(CAMERA, image(0), 20_000)]
    for key, payload, t in samples:
        assert rec.write(key, payload, t)
    assert rec.close() == [out]
    messages, metadata = read_all(out)
    assert [(m[0], m[5]) for m in messages] == [(k, p) for k, p, _ in samples]
    assert [m[2] for m in messages] == [t for _, _, t in samples]  # log time = receive time
    assert messages[3][3:5] == (1_003, 3)  # publish time = header stamp, sequence = header seq
    assert {m[0]: m[1] for m in messages} == {JOINTS: "surrogate.JointState", CAMERA: "foxglove.CompressedImage"}
    assert metadata[METADATA_NAME] == {"seed": "7"}
    assert json.loads(metadata["surrogate.recording_summary"]["per_key"]) == {JOINTS: 50, CAMERA: 1}
    with open(out, "rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    for channel in summary.channels.values():
        schema = summary.schemas[channel.schema_id]
        assert schema.encoding == "jsonschema" and channel.message_encoding == "json"
        model = JointState if channel.topic == JOINTS else CompressedImage
        assert schema.data == json_schema_bytes(model)


@pytest.mark.parametrize(
    ("key", "payload", "reason"),
    [
        (JOINTS, b"{oops", "Invalid JSON"),
        (JOINTS, Clock(header=Header(stamp_ns=1)).model_dump_json().encode(), "invalid JointState"),
        (JOINTS, b'{"header": {"stamp_ns": 1}, "name": ["a"], "position": [NaN]}', "finite number"),
        (JOINTS, b'{"header": {"stamp_ns": 1}, "name": ["a"]}', "position: Field required"),
        (JOINTS, b" " * (2 << 20), "exceeds the limit"),
        (f"{NS}/no/such/topic", b"{}", "matches no registered topic"),
    ],
)
def test_invalid_samples_are_kept_raw_with_reason(tmp_path: Path, key: str, payload: bytes, reason: str) -> None:
    rec = McapRecording(tmp_path / "r.mcap", NS, {})
    assert rec.write(JOINTS, joint_state(0), 1)
    assert not rec.write(key, payload, 2)
    assert rec.write(JOINTS, joint_state(1), 3)  # and the recording goes on
    rec.close()
    messages, _ = read_all(tmp_path / "r.mcap")
    invalid = [m for m in messages if m[0] == f"{NS}/_invalid"]
    assert len(invalid) == 1 and invalid[0][1] == "surrogate.Invalid"
    record = json.loads(invalid[0][5])
    assert record["key"] == key and reason in record["reason"] and record["size_bytes"] == len(payload)
    from services.recorder.invalid import InvalidSample

    assert InvalidSample.model_validate_json(invalid[0][5]).payload == payload
    assert rec.counts.invalid == {key: 1} and rec.counts.messages == 3


def test_split_by_size_and_by_duration_keeps_every_sample(tmp_path: Path) -> None:
    by_size = McapRecording(tmp_path / "s.mcap", NS, {}, WriterSettings(chunk_size_bytes=2_000, split_size_bytes=6_000))
    by_time = McapRecording(tmp_path / "t.mcap", NS, {}, WriterSettings(split_duration_s=1.0))
    for i in range(200):
        by_size.write(JOINTS, joint_state(i), i)
        by_time.write(JOINTS, joint_state(i), i * 25_000_000)  # 5 s in all
    for rec, stem, parts in ((by_size, "s", None), (by_time, "t", 5)):
        paths = rec.close()
        assert paths[0] == part_path(tmp_path / f"{stem}.mcap", 0, True) == tmp_path / f"{stem}_000.mcap"
        assert len(paths) > 1 if parts is None else len(paths) == parts
        seen = []
        for index, path in enumerate(paths):
            messages, metadata = read_all(path)
            assert metadata[METADATA_NAME]["part"] == str(index)
            seen += [m[5] for m in messages]
        assert seen == [joint_state(i) for i in range(200)]


def test_flush_puts_samples_on_disk_before_close(tmp_path: Path) -> None:
    now = [0.0]
    rec = McapRecording(tmp_path / "f.mcap", NS, {}, WriterSettings(flush_period_s=0.5), monotonic=lambda: now[0])
    for i in range(10):
        rec.write(JOINTS, joint_state(i), i)
    assert rec.flush_if_due() == pytest.approx(0.5)  # not due yet
    assert sum(1 for r in iter_intact(tmp_path / "f.mcap") if type(r).__name__ == "Message") == 0
    now[0] = 0.6
    rec.flush_if_due()
    scan = ScanResult()
    assert sum(1 for r in iter_intact(tmp_path / "f.mcap", scan) if type(r).__name__ == "Message") == 10
    assert not scan.complete
    rec.close()


def test_settings_refuse_a_flush_period_that_could_lose_more_than_a_second() -> None:
    with pytest.raises(ValueError, match="at most 1 s"):
        WriterSettings(flush_period_s=2.0)
    with pytest.raises(ValueError, match="compression"):
        WriterSettings(compression="gzip")  # type: ignore[arg-type]


def test_recover_rewrites_the_intact_front_of_a_cut_file(tmp_path: Path) -> None:
    source = tmp_path / "cut.mcap"
    now = [0.0]
    rec = McapRecording(source, NS, {"seed": "1"}, WriterSettings(flush_period_s=0.1), monotonic=lambda: now[0])
    for i in range(100):
        rec.write(JOINTS, joint_state(i), 1_000 + i)
        if i % 10 == 9:
            now[0] += 0.2
            rec.flush_if_due()
    rec.close()
    whole = source.read_bytes()
    for cut_at in (len(whole) - 1, len(whole) * 2 // 3, len(whole) // 3):
        cut = tmp_path / f"cut_{cut_at}.mcap"
        cut.write_bytes(whole[:cut_at])
        report = recover(cut)
        messages, metadata = read_all(report.output)
        assert [m[5] for m in messages] == [joint_state(i) for i in range(len(messages))], "a prefix, in order"
        assert report.messages == len(messages) and messages[-1][2] == report.last_log_time_ns
        assert metadata[METADATA_NAME] == {"seed": "1"} and "surrogate.recovered" in metadata
        assert report.was_complete == (cut_at == len(whole) - 1)  # only the footer's magic is missing
    assert recover(source, tmp_path / "copy.mcap").was_complete
    with pytest.raises(ValueError, match="must not overwrite"):
        recover(source, source)
    with pytest.raises(NotARecording, match="no such file"):
        recover(tmp_path / "missing.mcap")


def test_metadata_pairs_files_and_registry_version(tmp_path: Path) -> None:
    assert parse_pairs(["seed=3", "note=a=b"]) == {"seed": "3", "note": "a=b"}
    with pytest.raises(ValueError, match="KEY=VALUE"):
        parse_pairs(["seed"])
    stack = tmp_path / "stack.yaml"
    stack.write_text("name: drink\nseeds: {eeg: 1, user: 2}\n")
    assert load_metadata_file(stack) == {"name": "drink", "seeds": '{"eeg": 1, "user": 2}'}
    (tmp_path / "list.json").write_text("[1, 2]")
    with pytest.raises(ValueError, match="mapping"):
        load_metadata_file(tmp_path / "list.json")
    assert len(registry_version()) == 16 and registry_version() == registry_version()
    cfg = RecorderConfig(metadata=["seed=3"], metadata_file=str(stack))  # type: ignore[arg-type]
    assert cfg.user_metadata() == {"name": "drink", "seeds": '{"eeg": 1, "user": 2}', "seed": "3"}


def test_run_records_the_bus_and_declares_liveliness_after_subscribing(tmp_path: Path) -> None:
    bus = MemoryBus(role="evaluator")  # the recorder records ground truth too
    subscribed_when_alive: list[bool] = []

    def on_token(service: str, alive: bool) -> None:
        if service == "recorder" and alive:  # whoever waits for the token must miss nothing
            subscribed_when_alive.append(any(expr == f"{NS}/**" for expr, _ in bus.network._subscribers))

    bus.watch_liveliness(on_token)
    stop = threading.Event()
    cfg = RecorderConfig(out=str(tmp_path / "run.mcap"), metadata=["seed=5"])  # type: ignore[arg-type]
    paths: list[Path] = []
    worker = threading.Thread(target=lambda: paths.extend(run(bus, cfg, stop).paths))
    worker.start()
    deadline = time.monotonic() + 5
    while "recorder" not in bus.alive_services():
        assert time.monotonic() < deadline
        time.sleep(0.01)
    pub = bus.publisher("sim/joint_states")
    sent: list[Message] = []
    for i in range(20):
        message = JointState(header=pub.header(i), name=["a"], position=[float(i)])
        pub.publish(message)
        sent.append(message)
    bus.put_raw(JOINTS, b"not json")
    stop.set()
    worker.join(timeout=10)
    assert subscribed_when_alive == [True]
    assert "recorder" not in bus.alive_services()
    messages, metadata = read_all(paths[0])
    assert [m[5] for m in messages if m[0] == JOINTS] == [m.model_dump_json().encode() for m in sent]
    assert [m[0] for m in messages].count(f"{NS}/_invalid") == 1
    assert metadata[METADATA_NAME]["seed"] == "5" and metadata[METADATA_NAME]["namespace"] == NS


def test_zstd_level_is_applied_and_files_still_read(tmp_path: Path) -> None:
    from services.recorder.compression import set_zstd_level, zstd_level

    payloads = [image(i) for i in range(30)]
    sizes = {}
    for level in (1, 9):
        path = tmp_path / f"level{level}.mcap"
        rec = McapRecording(path, NS, {}, WriterSettings(zstd_level=level))
        assert zstd_level() == level
        for i, payload in enumerate(payloads):
            rec.write(CAMERA, payload, i)
        rec.close()
        messages, _ = read_all(path)
        assert [m[5] for m in messages] == payloads
        with open(path, "rb") as stream:
            summary = make_reader(stream).get_summary()
        assert summary is not None and {c.compression for c in summary.chunk_indexes} == {"zstd"}
        sizes[level] = path.stat().st_size
    assert sizes[9] <= sizes[1]  # a higher level never makes these files larger
    set_zstd_level(1)
    with pytest.raises(ValueError, match=r"1\.\.22"):
        set_zstd_level(0)
