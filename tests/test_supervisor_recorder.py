"""kill -9 of the recorder under ``surrogate up``: the file it leaves reads back to within one
second of the kill, the supervisor restarts it into a new file, and the stop closes that one."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import threading
import time
from pathlib import Path

import pytest
import yaml
from conftest import REPO, free_port, surrogate_command
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Message as McapMessage
from mcap.stream_reader import StreamReader
from test_supervisor_up import ROUTER, Up

from schemas.base import Header
from schemas.robot import Clock
from services.bus import open_bus
from services.config import BusConfig

pytestmark = pytest.mark.slow
RATE_HZ = 200.0


def read_truncated(path: Path) -> list[int]:
    """Header sequence numbers of the clock messages in a file that was never closed, read front
    to back with the official stream reader until the record the kill cut off."""
    seqs: list[int] = []
    with open(path, "rb") as stream:
        try:
            for record in StreamReader(stream).records:
                if isinstance(record, McapMessage):
                    message = json.loads(record.data)
                    if "real_time_factor" in message:
                        seqs.append(message["header"]["seq"])
        except (McapError, EOFError, ValueError) as exc:
            print(f"{path.name}: read stopped at the cut ({type(exc).__name__})")
    return seqs


def test_kill_9_recorder_loses_at_most_one_second(tmp_path: Path) -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    recordings = tmp_path / "recordings"
    stack = tmp_path / "rec.yaml"
    stack.write_text(
        yaml.safe_dump(
            {
                "services": {
                    "router": ROUTER,
                    "recorder": {
                        "command": ["surrogate", "record", "--directory", str(recordings)],
                        "depends_on": ["router"],
                        "restart": {"policy": "on-failure", "backoff_initial_s": 0.1},
                        "stop_last": True,
                    },
                }
            }
        )
    )
    up = Up(stack, "--connect", endpoint)
    try:
        up.wait_line(r"all 2 services ready", timeout=30)
        recorder_pid = int(up.wait_line(r"started recorder \(pid (\d+)\)").group(1))
        first_file = Path(up.wait_line(r"recording \S+ to (\S+\.mcap)").group(1))

        sent_at: list[float] = []  # monotonic send time of each seq
        stop_publishing = threading.Event()
        with open_bus(BusConfig(connect=(endpoint,))) as bus:
            pub = bus.publisher("sim/clock")

            def publish() -> None:
                period = 1.0 / RATE_HZ
                next_t = time.monotonic()
                while not stop_publishing.is_set():
                    seq = len(sent_at)
                    pub.publish(Clock(header=Header(stamp_ns=seq * 5_000_000, seq=seq)))
                    sent_at.append(time.monotonic())
                    next_t += period
                    time.sleep(max(0.0, next_t - time.monotonic()))

            publisher = threading.Thread(target=publish, daemon=True)
            publisher.start()
            time.sleep(2.25)
            killed_at = time.monotonic()
            os.kill(recorder_pid, signal.SIGKILL)
            up.wait_line(r"recorder killed by SIGKILL")
            restarted = up.lines.index(next(line for line in up.lines if "recorder killed by SIGKILL" in line))
            second_file = Path(up.wait_line(r"recording \S+ to (\S+\.mcap)", after=restarted).group(1))
            up.wait_line(r"liveliness token recorder is back after", after=restarted)
            time.sleep(1.0)
            stop_publishing.set()
            publisher.join(5)
            time.sleep(0.3)
        assert up.stop() == 0
    finally:
        up.kill_all()

    assert second_file != first_file, "the restarted recorder must not overwrite the file the killed one left"
    seqs = read_truncated(first_file)
    assert seqs, f"nothing readable in {first_file}"
    assert seqs == list(range(seqs[0], seqs[-1] + 1)), "messages missing or out of order before the cut"
    lost_s = killed_at - sent_at[seqs[-1]]
    print(
        f"kill -9 recorder: last recorded message sent {lost_s:.3f} s before the kill ({len(seqs)} messages readable)"
    )
    assert lost_s <= 1.0

    recovered = tmp_path / "recovered.mcap"
    result = subprocess.run(
        surrogate_command("record", "--recover", str(first_file), "--out", str(recovered)),
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 3, result.stderr  # recovered, but the cut lost the tail (as `mcap recover`)
    assert "was cut short" in result.stderr and "recovered" in result.stderr
    with open(recovered, "rb") as stream:
        channels = {c.topic for c in make_reader(stream).get_summary().channels.values()}  # type: ignore[union-attr]
    assert "surrogate/sim/clock" in channels

    with open(second_file, "rb") as stream:  # closed by the ordered stop: a seeking reader opens it
        reader = make_reader(stream)
        later = [
            json.loads(m.data)["header"]["seq"]
            for _, ch, m in reader.iter_messages()
            if ch.topic == "surrogate/sim/clock"
        ]
    assert later and later[-1] >= len(sent_at) - 1 - int(0.2 * RATE_HZ)
    assert later == list(range(later[0], later[-1] + 1))
