"""The bounded recorder on the wire: a real router, a recorder process whose writer is slowed to
a few MB/s (``--zstd-level 19`` on frames with 25 % noise, standing in for a slow disk) and a
publisher process that floods it with camera frames and base velocity commands at several times
what the writer takes (FLOOD_MB_S).
Resident memory stays within the bound plus a stated margin; no command is lost; the drop counts
are exact; heartbeat, summary metadata and exit status say so.

The flood is paced, not as fast as the bus: samples first land in the raw subscription's FIFO
(services/bus.py, bounded in samples, not bytes) until the recorder's transport thread moves
them into its bounded queue. An unpaced flood arrives in well under a second, and on a loaded
machine that thread is left waiting long enough for the FIFO to hold most of the flood (+65 and
+93 MB were seen at load 20-25); that measures the OS's scheduling, not the recorder's bound. At
FLOOD_MB_S that thread keeps up (+32 to +51 MB over the warm-up's peak at load 9-11, 60-72 of
110 frames dropped), while the writer still falls far behind: a recorder run with a 512 MB queue
against the same check grew by +106 MB."""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import threading
import time
from collections import Counter
from pathlib import Path

import pytest
from conftest import REPO, surrogate_command
from mcap.reader import make_reader

from schemas.health import ServiceHealth
from services.bus import open_bus
from services.config import BusConfig
from services.recorder.metadata import SUMMARY_NAME
from services.subscription import Received

pytestmark = pytest.mark.slow

BOUND_MB = 16
NOISE_FRACTION = 0.25
"""Random share of each frame, so zstd 19 is slow on them (without noise a loaded machine's
flood, slowed more than the writer, did not always reach the bound; with 10 % noise 24 of 110
frames were dropped at load 9, too few to be sure of drops on a quiet machine)."""
FLOOD_MB_S = 40.0
"""Pace of the measured flood's frames [MB/s]: several times what the slowed writer takes."""
MARGIN_MB = 48
"""Resident memory the recorder may add beyond its queue bound during the flood [MB]; measured
+22-36 MB beyond the bound in 6 runs here. It holds the sample being validated (its JSON and its decoded
pixels, ~2.5 MB), the open chunk (up to 4 MB) and its compressed copy, frames still in Zenoh's
receive FIFO (bounded in samples, not bytes, in services/bus.py) before the recorder's thread
takes them, and the allocator's slack (freed 1.2 MB buffers are not all returned to the OS at
once). The warm-up fills whole chunks first, so zstd's level-19 tables (~30 MB, sized by the
chunk) exist before the baseline is read."""


def rss_kb(pid: int, field: str = "VmRSS") -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return int(line.split()[1])
    raise LookupError(field)


def wait_for_empty_backlog(heartbeats: list[ServiceHealth], written: int, timeout_s: float = 60.0) -> None:
    """Until a heartbeat says the recorder has written ``written`` messages and holds no backlog
    (so the baseline is read with the warm-up on disk, not in the queue)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for beat in heartbeats[-2:]:
            found = re.search(r": (\d+) messages, \d+ invalid, backlog 0 ", beat.detail)
            if found and int(found[1]) >= written:
                return
        time.sleep(0.1)
    raise AssertionError(f"the warm-up was not written within {timeout_s} s: {heartbeats[-1:]}")


def flood(env: dict[str, str], images: int, commands_per_image: int, rate_mb_s: float = 0.0) -> Counter[str]:
    result = subprocess.run(
        [
            sys.executable,
            str(REPO / "tests" / "flood_peer.py"),
            "--images",
            str(images),
            "--commands-per-image",
            str(commands_per_image),
            "--rate-mb-s",
            str(rate_mb_s),
            "--noise-fraction",
            str(NOISE_FRACTION),
        ],
        cwd=REPO,
        env={**env, "PYTHONPATH": str(REPO)},
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    return Counter(json.loads(result.stdout.strip().splitlines()[-1])["sent"])


def test_a_flooded_recorder_stays_bounded_keeps_every_command_and_counts_every_drop(
    tmp_path: Path, router: BusConfig, bus_env: dict[str, str]
) -> None:
    out = tmp_path / "flood.mcap"
    recorder = subprocess.Popen(
        surrogate_command(
            "record",
            "--out",
            str(out),
            "--max-queue-mb",
            str(BOUND_MB),
            "--zstd-level",
            "19",
            "--flush-period-s",
            "0.5",
        ),
        cwd=REPO,
        env={**bus_env, "SURROGATE_LOG": "INFO"},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    heartbeats: list[ServiceHealth] = []
    try:
        with open_bus(router) as bus:
            deadline = time.monotonic() + 60
            while "recorder" not in bus.alive_services(timeout=0.5):
                assert time.monotonic() < deadline and recorder.poll() is None, "the recorder did not come up"

            def on_heartbeat(item: Received) -> None:
                assert isinstance(item.message, ServiceHealth)
                heartbeats.append(item.message)

            bus.subscribe("diag/{service}", "recorder", callback=on_heartbeat)
            sent = flood(bus_env, images=10, commands_per_image=5)  # warm-up: full chunks, zstd sized for them
            wait_for_empty_backlog(heartbeats, sum(sent.values()))
            # the baseline is the warm-up's peak, not the resident memory now: after the warm-up
            # the allocator may hand freed chunk buffers back to the OS or not (148-191 MB seen
            # here), and what grows back is the working set the warm-up already needed
            baseline_kb = rss_kb(recorder.pid, "VmHWM")
            Path(f"/proc/{recorder.pid}/clear_refs").write_text("5")  # reset the peak (VmHWM) to now
            peak_kb = [baseline_kb]
            sampling = threading.Event()

            def sample_rss() -> None:
                while not sampling.wait(0.005):
                    peak_kb[0] = max(peak_kb[0], rss_kb(recorder.pid))

            sampler = threading.Thread(target=sample_rss, daemon=True)
            sampler.start()
            sent += flood(bus_env, images=100, commands_per_image=20, rate_mb_s=FLOOD_MB_S)
            time.sleep(1.5)  # a heartbeat during the backlog
            sampling.set()
            sampler.join()
            peak_kb[0] = max(peak_kb[0], rss_kb(recorder.pid, "VmHWM"))
            recorder.send_signal(signal.SIGINT)
            _, stderr = recorder.communicate(timeout=120)
    finally:
        if recorder.poll() is None:
            recorder.kill()
            recorder.wait()

    image_key, command_key = "surrogate/sim/camera/rgb", "surrogate/cmd/base_velocity"
    with open(out, "rb") as stream:
        reader = make_reader(stream)
        written = Counter(channel.topic for _, channel, _ in reader.iter_messages())
        summary = {m.name: m.metadata for m in reader.iter_metadata()}[SUMMARY_NAME]
    dropped = json.loads(summary["dropped_per_key"])
    growth_mb = (peak_kb[0] - baseline_kb) / 1e3
    print(
        f"sent {dict(sent)}; written {dict(written)}; dropped {dropped}; "
        f"resident memory {baseline_kb / 1e3:.0f} MB at the warm-up's peak, flood's peak +{growth_mb:.1f} MB (bound {BOUND_MB} MB)"
    )
    assert written[command_key] == sent[command_key] and dropped.get(command_key, 0) == 0, "a command was lost"
    assert dropped.get(image_key, 0) > 0, "the flood did not reach the bound: the test shows nothing"
    for key, count in sent.items():
        assert written[key] + dropped.get(key, 0) == count, f"{key}: the books do not balance"
    assert summary["dropped"] == str(sum(dropped.values()))
    assert growth_mb <= BOUND_MB + MARGIN_MB

    assert recorder.returncode == 3, stderr
    assert re.search(rf"dropped {sum(dropped.values())} samples \(.*{image_key} {dropped[image_key]}\b", stderr), stderr
    assert "--max-queue-mb" in stderr
    total = sum(dropped.values())
    beats = [
        h for h in heartbeats if f"dropped {total} (" in h.detail and f"{image_key} {dropped[image_key]}" in h.detail
    ]
    assert beats and all(h.state == "degraded" for h in beats), [h.detail for h in heartbeats]
