"""Bad files get a clear failure: ``surrogate record --recover`` and ``surrogate replay`` on a file
that is not MCAP, an empty file and a truncated file. Not MCAP or empty: exit 2 with the reason,
nothing written, the bus never contacted. Truncated: the intact part is recovered or replayed,
how much is reported, exit 3 (as ``mcap recover`` exits 3 when it lost data)."""

from __future__ import annotations

import re
import subprocess
import threading
import time
from pathlib import Path

import pytest
from conftest import REPO, free_port, surrogate_command
from mcap.reader import make_reader

from schemas.base import Header
from schemas.registry import key_for
from schemas.robot import JointState
from services.bus import open_bus
from services.config import BusConfig
from services.recorder.file_check import MCAP_MAGIC, NotARecording, check_recording
from services.recorder.recover import ScanResult, iter_intact, recover
from services.recorder.writer import McapRecording, WriterSettings

JOINTS = key_for("sim/joint_states")
MESSAGES = 200


def joint_state(i: int) -> bytes:
    return (
        JointState(header=Header(stamp_ns=i * 5_000_000, seq=i), name=["a"], position=[0.1 * i])
        .model_dump_json()
        .encode()
    )


def bad_file(tmp_path: Path, kind: str) -> Path:
    path = tmp_path / f"{kind}.mcap"
    if kind == "not_mcap":
        path.write_text("name: demo\nservices: {}\n")  # a stack file saved under the wrong name
    elif kind == "empty":
        path.write_bytes(b"")
    return path


def truncated_file(tmp_path: Path) -> tuple[Path, ScanResult]:
    """A recording of MESSAGES joint states in 20 flushed chunks, cut in the middle of the file."""
    whole = tmp_path / "whole.mcap"
    now = [0.0]
    rec = McapRecording(whole, "surrogate", {}, WriterSettings(flush_period_s=0.1), monotonic=lambda: now[0])
    base_ns = 1_700_000_000_000_000_000
    for i in range(MESSAGES):
        rec.write(JOINTS, joint_state(i), base_ns + i * 5_000_000)
        if i % 10 == 9:
            now[0] += 0.2
            rec.flush_if_due()
    rec.close()
    data = whole.read_bytes()
    cut = tmp_path / "truncated.mcap"
    cut.write_bytes(data[: len(data) // 2])
    scan = ScanResult()
    for _ in iter_intact(cut, scan):
        pass
    assert 0 < scan.messages < MESSAGES and scan.stopped_because
    return cut, scan


def run(*args: str, timeout: float = 60) -> subprocess.CompletedProcess[str]:
    return subprocess.run(surrogate_command(*args), cwd=REPO, capture_output=True, text=True, timeout=timeout)


EXPECTED = {"not_mcap": r"not an MCAP file \(starts with b'name: de'", "empty": r"empty file \(0 bytes\)"}


def test_check_recording_names_what_it_found(tmp_path: Path) -> None:
    for kind, reason in EXPECTED.items():
        with pytest.raises(NotARecording, match=reason):
            check_recording(bad_file(tmp_path, kind))
    short = tmp_path / "short.mcap"
    short.write_bytes(MCAP_MAGIC[:5])
    with pytest.raises(NotARecording, match="too short, 5 bytes"):
        check_recording(short)
    with pytest.raises(NotARecording, match="not a regular file"):
        check_recording(tmp_path)
    with pytest.raises(NotARecording, match="no such file"):
        check_recording(tmp_path / "nowhere.mcap")
    with pytest.raises(NotARecording, match="expected a Header record"):
        (tmp_path / "odd.mcap").write_bytes(MCAP_MAGIC + b"\x05rest")
        check_recording(tmp_path / "odd.mcap")


@pytest.mark.parametrize("kind", ["not_mcap", "empty"])
def test_recover_refuses_a_file_that_is_not_a_recording_and_writes_nothing(tmp_path: Path, kind: str) -> None:
    source = bad_file(tmp_path, kind)
    result = run("record", "--recover", str(source))
    assert result.returncode == 2, result.stderr
    assert "surrogate record --recover:" in result.stderr and "nothing written" in result.stderr
    assert any(re.search(EXPECTED[kind], line) for line in result.stderr.splitlines()), result.stderr
    assert not (tmp_path / f"{kind}.recovered.mcap").exists()
    with pytest.raises(NotARecording):
        recover(source)
    assert not (tmp_path / f"{kind}.recovered.mcap").exists()


def test_recover_of_a_truncated_file_says_how_much_it_kept_and_exits_3(tmp_path: Path) -> None:
    source, scan = truncated_file(tmp_path)
    out = tmp_path / "fixed.mcap"
    result = run("record", "--recover", str(source), "--out", str(out))
    assert result.returncode == 3, result.stderr
    span_s = (scan.last_log_time_ns - scan.first_log_time_ns) * 1e-9  # type: ignore[operator]
    assert f"recovered {scan.messages} messages, {span_s:.2f} s of log time" in result.stderr, result.stderr
    assert "was cut short" in result.stderr and "whatever followed is lost" in result.stderr
    with open(out, "rb") as stream:
        recovered = [m.data for _, _, m in make_reader(stream).iter_messages()]
    assert recovered == [joint_state(i) for i in range(scan.messages)]


@pytest.mark.parametrize("kind", ["not_mcap", "empty"])
def test_replay_refuses_a_file_that_is_not_a_recording_before_connecting(tmp_path: Path, kind: str) -> None:
    nobody = f"tcp/127.0.0.1:{free_port()}"  # no router: reaching the bus would fail differently, later
    result = run("replay", str(bad_file(tmp_path, kind)), "--connect", nobody, timeout=30)
    assert result.returncode == 2, result.stderr
    assert "argument FILE:" in result.stderr, result.stderr
    assert any(re.search(EXPECTED[kind], line) for line in result.stderr.splitlines()), result.stderr
    assert "router" not in result.stderr  # it never tried the bus


def test_replay_of_a_truncated_file_sends_the_intact_part_and_exits_3(tmp_path: Path, router: BusConfig) -> None:
    source, scan = truncated_file(tmp_path)
    received: list[bytes] = []
    lock = threading.Lock()

    def on_sample(_key: str, payload: bytes) -> None:
        with lock:
            received.append(payload)

    with open_bus(router) as bus:
        cancel = bus.subscribe_raw("sim/joint_states", on_sample)
        result = run("replay", str(source), "--rate", "0", "--connect", router.connect[0])
        deadline = time.monotonic() + 5
        while len(received) < scan.messages and time.monotonic() < deadline:
            time.sleep(0.05)
        cancel()
    assert result.returncode == 3, result.stderr
    assert f"sent {scan.messages} messages in the last pass" in result.stderr, result.stderr
    assert f"is cut short after {scan.messages} messages" in result.stderr
    assert "surrogate record --recover" in result.stderr
    assert received == [joint_state(i) for i in range(scan.messages)]
