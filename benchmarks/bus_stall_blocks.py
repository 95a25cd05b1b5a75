"""A stopped subscriber on the camera key, interleaved with its absence in one router.

``bus_latency.py`` compares whole runs with and without a stopped subscriber, each with a fresh
router; on a loaded machine the load drifts between runs by more than the 10 % to be shown. Here
one router, one healthy receiver (typed, in its own process) and one sender alternate blocks:
a fresh extra subscriber to ``sim/camera/rgb`` is started, stopped (SIGSTOP) and kept stopped
for a block of frames, then killed (the router sees its link close at once) and a block follows
without it. Frames (``CompressedImage`` of a 320x240 rgb8 frame's bytes) and joint states
alternate at 200 Hz each. The figures are the medians over blocks of each block's p50 and p99,
their ratios (stopped / without; target within 10 %) and the frames and states the healthy
receiver lost per condition.

  python benchmarks/bus_stall_blocks.py [--blocks 5] [--frames 400] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _bus_harness import RESULTS, child_env, router, write_json
from bus_latency import image_bytes, large_message, small_message

PERIOD_S = 0.005
SKIP = 20
"""Samples at the start of each block left out (the stopped subscriber's buffers filling)."""


def _bus():  # type: ignore[no-untyped-def]
    from services.bus import open_bus
    from services.config import BusConfig

    return open_bus(BusConfig(connect=(os.environ["SURROGATE_CONNECT"],)))


def receive(out: Path) -> None:
    signal.pthread_sigmask(signal.SIG_BLOCK, [signal.SIGTERM])
    bus = _bus()
    latencies: dict[str, list[tuple[int, int]]] = {"large": [], "small": []}

    def note(label: str):  # type: ignore[no-untyped-def]
        return lambda item: latencies[label].append(
            (item.message.header.seq, time.monotonic_ns() - item.message.header.stamp_ns)
        )

    bus.subscribe("sim/camera/rgb", callback=note("large"))
    bus.subscribe("sim/joint_states", callback=note("small"))
    undeclare = bus.declare_alive("stall_blocks_sink")  # kept: a dropped token is undeclared
    signal.sigwait([signal.SIGTERM])
    out.write_text(json.dumps(latencies))
    undeclare()
    os._exit(0)


def stalled(index: str) -> None:
    signal.pthread_sigmask(signal.SIG_BLOCK, [signal.SIGTERM])
    bus = _bus()
    bus.subscribe("sim/camera/rgb")
    undeclare = bus.declare_alive(f"stall_blocks_stopped_{index}")
    signal.sigwait([signal.SIGTERM])
    undeclare()
    os._exit(0)


def _wait_alive(bus, name: str, proc: subprocess.Popen[bytes]) -> None:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + 60
    while name not in bus.alive_services(timeout=0.5):
        if time.monotonic() > deadline or proc.poll() is not None:
            raise RuntimeError(f"{name} did not come up")


def _summary(received: list[tuple[int, int]], spans: list[tuple[str, int, int]]) -> dict[str, object]:
    got = {int(s): latency for s, latency in received}
    per: dict[str, dict[str, list[float]]] = {}
    for condition, first, end in spans:
        values = sorted(got[s] / 1e3 for s in range(first + SKIP, end) if s in got)
        row = per.setdefault(condition, {"p50_us": [], "p99_us": [], "lost": []})
        row["p50_us"].append(round(values[len(values) // 2], 1))
        row["p99_us"].append(round(values[int(0.99 * (len(values) - 1))], 1))
        row["lost"].append(sum(1 for s in range(first, end) if s not in got))
    p50 = {c: statistics.median(row["p50_us"]) for c, row in per.items()}
    p99 = {c: statistics.median(row["p99_us"]) for c, row in per.items()}
    return {
        "per_block": per,
        "ratio_p50": round(p50["stopped"] / p50["without"], 3),
        "ratio_p99": round(p99["stopped"] / p99["without"], 3),
        "lost": {c: sum(row["lost"]) for c, row in per.items()},
    }


def run(blocks: int, frames: int, tmp: Path) -> dict[str, object]:
    from services.bus import open_bus
    from services.config import BusConfig

    spans: list[tuple[str, int, int]] = []
    out = tmp / "latencies.json"
    with router() as endpoint:
        env = child_env(endpoint)
        sink = subprocess.Popen([sys.executable, __file__, "--role", "receive", "--out", str(out)], env=env)
        try:
            with open_bus(BusConfig(connect=(endpoint,))) as bus:
                _wait_alive(bus, "stall_blocks_sink", sink)
                frames_pub, states_pub = bus.publisher("sim/camera/rgb"), bus.publisher("sim/joint_states")
                pixels, seq = image_bytes(), 0

                def publish(n: int) -> tuple[int, int]:
                    nonlocal seq
                    first, due = seq, time.monotonic()
                    for _ in range(n):
                        states_pub.publish(small_message(time.monotonic_ns(), seq))
                        due += PERIOD_S / 2
                        time.sleep(max(0.0, due - time.monotonic()))
                        frames_pub.publish(large_message(time.monotonic_ns(), seq, pixels))
                        seq += 1
                        due += PERIOD_S / 2
                        time.sleep(max(0.0, due - time.monotonic()))
                    return first, seq

                publish(100)  # warm-up
                for b in range(blocks):
                    extra = subprocess.Popen([sys.executable, __file__, "--role", "stalled", "--out", str(b)], env=env)
                    try:
                        _wait_alive(bus, f"stall_blocks_stopped_{b}", extra)
                        extra.send_signal(signal.SIGSTOP)
                        time.sleep(0.2)
                        spans.append(("stopped", *publish(frames)))
                    finally:
                        extra.kill()
                        extra.wait()
                    time.sleep(0.5)
                    spans.append(("without", *publish(frames)))
                time.sleep(0.5)
        finally:
            sink.send_signal(signal.SIGTERM)
            try:
                sink.wait(timeout=30)
            except subprocess.TimeoutExpired:
                sink.kill()
    received = json.loads(out.read_text())
    figures: dict[str, object] = {label: _summary(received[label], spans) for label in ("large", "small")}
    figures["blocks"], figures["frames_per_block"] = blocks, frames
    return figures


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--blocks", type=int, default=5, help="pairs of blocks (stopped subscriber, none)")
    parser.add_argument("--frames", type=int, default=400, help="frames (and states) per block")
    parser.add_argument("--json", type=Path, default=RESULTS / "bus_stall_blocks.json")
    parser.add_argument("--role", choices=["send", "receive", "stalled"], default="send", help=argparse.SUPPRESS)
    parser.add_argument("--out", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.role == "receive":
        receive(Path(args.out))
    if args.role == "stalled":
        stalled(args.out)
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        figures = run(args.blocks, args.frames, Path(tmp))
    for label in ("large", "small"):
        f = figures[label]
        print(
            f"{label}: stopped / without p50 x{f['ratio_p50']:.2f}, p99 x{f['ratio_p99']:.2f}; "  # type: ignore[index]
            f"lost {f['lost']}"  # type: ignore[index]
        )
    write_json(figures, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
