"""``surrogate topics`` and ``surrogate echo``: pure helpers, then the real commands on a real router."""

from __future__ import annotations

import json
import subprocess
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from conftest import REPO, surrogate_command

from schemas.base import Header, Time
from schemas.foxglove import CompressedImage
from schemas.robot import Clock
from services.bus import open_bus
from services.codec import encode
from services.config import BusConfig
from services.introspect.echo import elide, format_sample, key_expression
from services.introspect.traffic import TrafficCounter, format_table, human_bytes

NS = "surrogate"


def clock_payload(seq: int) -> bytes:
    from schemas.registry import topic

    return encode(topic("sim/clock"), f"{NS}/sim/clock", Clock(header=Header(stamp_ns=seq * 10_000_000, seq=seq)))


def test_traffic_counter_rates_types_and_invalid() -> None:
    counter = TrafficCounter(NS)
    for i in range(11):
        counter.add(f"{NS}/sim/clock", clock_payload(i), now_s=i * 0.01)
    counter.add(f"{NS}/sim/clock", b"{not json", now_s=0.105)
    counter.add(f"{NS}/nowhere/x", b"{}", now_s=0.05)
    rows = {r["key"]: r for r in counter.rows(window_s=1.0)}
    clock = rows[f"{NS}/sim/clock"]
    assert clock["type"] == "surrogate.Clock"
    assert clock["messages"] == 12 and clock["invalid"] == 1
    assert clock["rate_hz"] == pytest.approx(11 / 0.105, rel=1e-3)
    assert "invalid Clock: <root>: Invalid JSON" in str(clock["last_invalid_reason"])
    unknown = rows[f"{NS}/nowhere/x"]
    assert unknown["type"] == "?" and unknown["invalid"] == 1 and unknown["rate_hz"] == 1.0


def test_table_and_units() -> None:
    assert human_bytes(812) == "812 B" and human_bytes(12_345) == "12.3 kB" and human_bytes(4.56e6) == "4.56 MB"
    text = format_table(["key", "Hz"], [["a/b", "1.0"], ["c", "200.0"]], right={1})
    assert text.splitlines() == ["key     Hz", "---  -----", "a/b    1.0", "c    200.0"]


def test_key_expression_accepts_topic_names_keys_and_wildcards() -> None:
    assert key_expression("sim/joint_states", NS) == "sim/joint_states"
    assert key_expression("cmd/joints/{group}", NS) == "cmd/joints/*"
    assert key_expression("cmd/joints/head", NS) == "cmd/joints/head"
    assert key_expression("surrogate/bci/**", NS) == "bci/**"


def test_no_data_elides_only_base64_fields() -> None:
    from schemas.registry import topic

    header = Header(stamp_ns=5, frame_id="cam")
    image = CompressedImage(header=header, timestamp=Time.from_ns(5), frame_id="cam", format="jpeg", data=bytes(16))
    key = f"{NS}/sim/camera/rgb"
    out, err = format_sample(
        key, encode(topic("sim/camera/rgb"), key, image), NS, raw=False, no_data=True, pretty=False
    )
    assert err is None and out is not None
    message = json.loads(out)["message"]
    assert message["data"] == "<16 bytes elided>" and message["format"] == "jpeg"
    assert elide({"data": [1, 2]}, {"data"}) == {"data": [1, 2]}  # EEG arrays are not base64: kept


def test_invalid_sample_is_reported_with_key_and_reason() -> None:
    out, err = format_sample(
        f"{NS}/sim/clock", b'{"header": {"stamp_ns": -1}}', NS, raw=False, no_data=False, pretty=False
    )
    assert out is None and err is not None
    assert err.startswith(f"invalid message on {NS}/sim/clock: invalid Clock: header.stamp_ns")
    raw, _ = format_sample(f"{NS}/sim/clock", b"{oops", NS, raw=True, no_data=False, pretty=False)
    assert raw is not None and json.loads(raw)["payload"] == "{oops"


@pytest.fixture()
def clock_publisher(router: BusConfig) -> Iterator[BusConfig]:
    """Publishes sim/clock at 50 Hz and one malformed sample every 0.2 s; declares token ``tester``."""
    stop = threading.Event()
    with open_bus(router) as bus:
        undeclare = bus.declare_alive("tester")
        pub = bus.publisher("sim/clock")

        def loop() -> None:
            seq = 0
            while not stop.is_set():
                pub.publish(Clock(header=pub.header(seq * 20_000_000)))
                if seq % 10 == 0:
                    bus.put_raw(f"{NS}/sim/clock", b'{"header": "not an object"}')
                seq += 1
                time.sleep(0.02)

        thread = threading.Thread(target=loop, daemon=True)
        thread.start()
        try:
            yield router
        finally:
            stop.set()
            thread.join(2)
            undeclare()


@pytest.mark.slow
def test_topics_lists_keys_rates_invalid_and_tokens(clock_publisher: BusConfig, tmp_path: Path) -> None:
    out_json = tmp_path / "topics.json"
    result = subprocess.run(
        surrogate_command("topics", "--window", "2", "--json", str(out_json), "--connect", clock_publisher.connect[0]),
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0, result.stderr
    data = json.loads(out_json.read_text())
    clock = next(r for r in data["keys"] if r["key"] == f"{NS}/sim/clock")
    assert clock["type"] == "surrogate.Clock"
    assert 30 < clock["rate_hz"] < 70  # 50 Hz valid + 5 Hz malformed, on a shared machine
    assert clock["invalid"] >= 5 and clock["invalid"] <= clock["messages"] // 5
    assert "tester" in data["liveliness"]
    assert "surrogate/sim/clock" in result.stdout and "surrogate/health/tester" in result.stdout


@pytest.mark.slow
def test_echo_prints_decoded_messages_and_reports_bad_ones(clock_publisher: BusConfig) -> None:
    result = subprocess.run(
        surrogate_command(
            "echo", "sim/clock", "--count", "12", "--timeout", "10", "--connect", clock_publisher.connect[0]
        ),
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0, result.stderr
    lines = [json.loads(line) for line in result.stdout.splitlines()]
    assert len(lines) == 12
    assert all(line["type"] == "surrogate.Clock" and line["key"] == f"{NS}/sim/clock" for line in lines)
    seqs = [line["message"]["header"]["seq"] for line in lines]
    assert seqs == list(range(seqs[0], seqs[0] + 12))
    assert f"invalid message on {NS}/sim/clock" in result.stderr


@pytest.mark.slow
def test_echo_times_out_on_a_silent_key(router: BusConfig) -> None:
    result = subprocess.run(
        surrogate_command("echo", "bci/intent", "--timeout", "1", "--connect", router.connect[0]),
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 1
    assert "nothing on surrogate/bci/intent for 1 s" in result.stderr
