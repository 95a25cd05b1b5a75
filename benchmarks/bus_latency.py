"""One-way latency through the Zenoh router, typed (validation included) and raw zenoh-python.

A sender (this process) and a receiver (a child process) are clients of a fresh router on
loopback. At 200 Hz the sender stamps ``time.monotonic_ns()`` (system-wide on Linux, so both
processes read the same clock), builds the message (pydantic validation), serialises and
publishes it; the receiver decodes and validates it and reads the clock again in its callback.
``small`` is a ~300-byte ``JointState`` on ``sim/joint_states``; ``large`` a 320x240 rgb8
frame's bytes in a ``CompressedImage`` on ``sim/camera/rgb``: 230 KB of payload with 140 bytes of
JSON as the attachment on the wire (``services.binary_form``; 307 KB in the standard base64 JSON
form). Payloads of the same sizes as the typed samples on the wire (bytes plus JSON) go through a bare
zenoh-python publisher/subscriber in the same run, interleaved, as the reference
(``services.bus.BareZenoh``: the same client session with nothing of the bus on top).
A last phase measures back-to-back ping-pong (round trip / 2, typed ``JointCommand`` both ways,
and raw), the condition of the ~90 µs reference in ``FACTS.md``: at 200 Hz the threads sleep
between messages and every message pays the wake-up. Then everything again with one more
subscriber to the large key that is stopped (SIGSTOP) for the whole run: ``stalled_subscriber``
gives its figures and their ratio to the runs without (alternated, medians over ``--stall-repeats``;
target: within 10 %). ``ratio_to_raw_p50`` / ``ratio_to_raw_p99`` compare typed with raw in the
first run; ``send_side`` says how long each sender took from its stamp to the put's return (for
the typed path: building and validating the message, serialising it), the share of the latency
spent before the message leaves.

  python benchmarks/bus_latency.py [--count 1000] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import struct
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _bus_harness import RESULTS, child_env, percentiles_us, router, table, write_json

RATE_HZ = 200.0
WARMUP = 50
TARGET_SMALL_P50_US = 120.0
TARGET_SMALL_P99_US = 1000.0
IMAGE_W, IMAGE_H = 320, 240
RECEIVED = ("small", "large", "raw_small", "raw_large")
RAW_KEYS = {"small": "bench/raw/small", "large": "bench/raw/large"}
RAW_PING, RAW_PONG = "bench/raw/ping", "bench/raw/pong"
PING_GROUP, PONG_GROUP = "head", "torso"  # JointCommand on cmd/joints/head out, cmd/joints/torso back


def ping_message(stamp_ns: int, seq: int, group: str):  # type: ignore[no-untyped-def]
    from schemas.base import Header
    from schemas.robot import JointCommand

    return JointCommand(
        header=Header(stamp_ns=stamp_ns, frame_id="root_link", seq=seq),
        group=group,  # type: ignore[arg-type]
        name=[
            "neck_pitch",
            "neck_roll",
            "neck_yaw",
            "torso_yaw",
            "torso_roll",
            "torso_pitch",
            "l_shoulder_pitch",
            "r_shoulder_pitch",
        ],
        position=[0.1234567, -0.2345678, 0.3456789, 0.0123456, -0.0234567, 0.0345678, -0.4567891, 0.5678912],
    )


def small_message(stamp_ns: int, seq: int):  # type: ignore[no-untyped-def]
    from schemas.base import Header
    from schemas.robot import JointState

    return JointState(
        header=Header(stamp_ns=stamp_ns, frame_id="root_link_upper", seq=seq),
        name=["neck_pitch", "neck_roll", "neck_yaw", "torso_yaw", "torso_roll"],
        position=[0.1234567, -0.2345678, 0.3456789, 0.0123456, -0.0234567],
        velocity=[0.0101, 0.0202, 0.0303, 0.0404, 0.0505],
        effort=[1.51, 2.52, 0.53, 3.54, 4.55],
    )


def image_bytes() -> bytes:
    import numpy as np

    rng = np.random.default_rng(0)
    yy, xx = np.mgrid[0:IMAGE_H, 0:IMAGE_W]
    img = np.stack([xx * 255 / IMAGE_W, yy * 255 / IMAGE_H, (xx + yy) * 0.3], -1) + rng.normal(
        0, 2, (IMAGE_H, IMAGE_W, 3)
    )
    return bytes(np.clip(img, 0, 255).astype(np.uint8).tobytes())


def large_message(stamp_ns: int, seq: int, data: bytes):  # type: ignore[no-untyped-def]
    from schemas.base import Header
    from schemas.foxglove import CompressedImage

    header = Header(stamp_ns=stamp_ns, frame_id="camera_optical", seq=seq)
    # sim/camera/rgb carries CompressedImage now; the bytes keep the size of a raw frame
    return CompressedImage(**CompressedImage.stamp_fields(header), format="jpeg", data=data)


def wire_size(publisher, message) -> int:  # type: ignore[no-untyped-def]
    """Bytes ``publisher`` puts on the wire for ``message``: its JSON plus its binary field."""
    from services.codec import encode_parts

    payload, binary = encode_parts(publisher.topic, publisher.key, message)
    return len(payload) + (len(binary.data) if binary is not None else 0)


def stage_costs(runs: int) -> dict[str, float]:
    """Median µs of each step of the large message's way, each timed alone with a 5 ms sleep
    between calls (as cold as at 200 Hz), in the standard base64 JSON form and the binary
    form: where the typed path's time goes beside the raw path's copy."""
    from schemas.registry import DEFAULT_NAMESPACE, topic
    from services.binary_form import binary_encoding, standard_json
    from services.codec import decode, encode, encode_parts

    t = topic("sim/camera/rgb")
    key = t.key(DEFAULT_NAMESPACE)
    pixels = image_bytes()
    message = large_message(1, 1, pixels)
    standard = encode(t, key, message)
    payload, binary = encode_parts(t, key, message)
    assert binary is not None
    data = binary.data
    steps: dict[str, Callable[[], object]] = {
        "build": lambda: large_message(1, 1, pixels),
        "encode_base64_json": lambda: encode(t, key, message),
        "encode_binary_form": lambda: encode_parts(t, key, message),
        "decode_base64_json": lambda: decode(key, standard, DEFAULT_NAMESPACE),
        "decode_binary_form": lambda: decode(key, payload, DEFAULT_NAMESPACE, binary),
        "splice_standard_json": lambda: standard_json(data, payload, binary_encoding(binary.field)),
        "copy_frame_bytes": lambda: bytes(bytearray(data)),
    }
    costs: dict[str, list[int]] = {name: [] for name in steps}
    for _ in range(runs):
        for name, step in steps.items():
            time.sleep(0.005)
            start = time.perf_counter_ns()
            step()
            costs[name].append(time.perf_counter_ns() - start)
    return {name: round(statistics.median(values) / 1e3, 1) for name, values in costs.items()}


# -- receiver (child process) -------------------------------------------------------------------
def receive(out: Path) -> None:
    from services.bus import BareZenoh, open_bus
    from services.config import bus_config_from_args

    latencies: dict[str, list[int]] = {"small": [], "large": [], "raw_small": [], "raw_large": []}
    cfg = bus_config_from_args(argparse.Namespace(connect=None, listen=None, namespace=None, zenoh_config=None))
    bus = open_bus(cfg)

    def typed(label: str) -> Callable[..., None]:
        def on_message(item) -> None:  # type: ignore[no-untyped-def]
            latencies[label].append(time.monotonic_ns() - item.message.header.stamp_ns)

        return on_message

    bus.subscribe("sim/joint_states", callback=typed("small"))
    bus.subscribe("sim/camera/rgb", callback=typed("large"))
    pong = bus.publisher("cmd/joints/{group}", PONG_GROUP)
    bus.subscribe(
        "cmd/joints/{group}",
        PING_GROUP,
        callback=lambda item: pong.publish(
            ping_message(item.message.header.stamp_ns, item.message.header.seq, PONG_GROUP)
        ),
    )  # type: ignore[attr-defined]
    raw = BareZenoh(cfg)
    raw_pong = raw.publisher(RAW_PONG, express=True)
    raw.subscribe(RAW_PING, raw_pong)
    for label, key in RAW_KEYS.items():

        def on_payload(payload: bytes, label: str = f"raw_{label}") -> None:
            stamp = struct.unpack_from("<q", payload)[0]
            latencies[label].append(time.monotonic_ns() - stamp)

        raw.subscribe(key, on_payload)
    undeclare = bus.declare_alive("bench_latency_sink")
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    parent = os.getppid()
    while not stop.wait(0.2) and os.getppid() == parent:  # never outlive the sender
        pass
    undeclare()
    out.write_text(json.dumps(latencies))
    os._exit(0)  # a benchmark child: no need to wait for the sessions to close


# -- sender (this process) ----------------------------------------------------------------------
def paced(count: int, typed: Callable[[int], None], bare: Callable[[int], None]) -> None:
    """Both streams at ``RATE_HZ``, interleaved half a period apart, so the typed and the raw
    path see the same machine load (other processes on these 2 cores come and go)."""
    period = 1.0 / RATE_HZ
    due = time.monotonic()
    for i in range(count + WARMUP):
        bare(i)
        due += period / 2
        time.sleep(max(0.0, due - time.monotonic()))
        typed(i)
        due += period / 2
        time.sleep(max(0.0, due - time.monotonic()))


def ping_pong(count: int, send: Callable[[int], None], replied: threading.Event) -> None:
    """Back to back: the next ping leaves as soon as the previous pong is back (hot threads, the
    way the FACTS reference of ~90 µs one way was measured: round trip / 2)."""
    for i in range(count + WARMUP):
        replied.clear()
        send(i)
        if not replied.wait(2.0):
            raise RuntimeError(f"ping {i} got no reply within 2 s")


class _SkipPing(Exception):
    """Leave the ping-pong phase out of a run (the stalled-subscriber runs)."""


def stalled_subscriber() -> None:
    """A subscriber to the large key (and its raw twin); the benchmark stops it with SIGSTOP."""
    from services.bus import BareZenoh, open_bus
    from services.config import bus_config_from_args

    cfg = bus_config_from_args(argparse.Namespace(connect=None, listen=None, namespace=None, zenoh_config=None))
    with open_bus(cfg) as bus:
        bus.subscribe("sim/camera/rgb")
        raw = BareZenoh(cfg)
        raw.subscribe(RAW_KEYS["large"], lambda payload: None)
        undeclare = bus.declare_alive("bench_stalled")
        signal.sigwait([signal.SIGTERM])
        undeclare()
        raw.close()


def run(count: int, endpoint: str, tmp: Path, stall: bool = False) -> dict[str, list[int]]:
    from services.bus import open_bus
    from services.config import BusConfig

    stalled = None
    if stall:
        stalled = subprocess.Popen([sys.executable, __file__, "--role", "stalled"], env=child_env(endpoint))
        with open_bus(BusConfig(connect=(endpoint,))) as watcher:
            deadline = time.monotonic() + 30
            while "bench_stalled" not in watcher.alive_services(timeout=0.5):
                if time.monotonic() > deadline:
                    raise RuntimeError("the stalled subscriber did not come up")
        stalled.send_signal(signal.SIGSTOP)
    try:
        # no ping-pong beside a stopped client: the pong subscription declared mid-run must reach
        # every face, the stopped one too, and the router waits for it (up to Zenoh's 5 s
        # wait_before_close) before it routes anything else (measured: a ping unanswered for 2 s)
        return _run(count, endpoint, tmp, ping=not stall)
    finally:
        if stalled is not None:
            stalled.send_signal(signal.SIGCONT)
            stalled.terminate()
            stalled.wait(timeout=30)


def _run(count: int, endpoint: str, tmp: Path, ping: bool = True) -> dict[str, list[int]]:
    from services.bus import BareZenoh, open_bus
    from services.config import BusConfig

    out = tmp / "latencies.json"
    sink = subprocess.Popen([sys.executable, __file__, "--role", "receive", "--out", str(out)], env=child_env(endpoint))
    try:
        bus = open_bus(BusConfig(connect=(endpoint,)))
        raw = BareZenoh(BusConfig(connect=(endpoint,)))
    except BaseException:
        sink.kill()
        raise
    try:
        deadline = time.monotonic() + 30
        while "bench_latency_sink" not in bus.alive_services(timeout=0.5):
            if time.monotonic() > deadline or sink.poll() is not None:
                raise RuntimeError("the receiver did not come up")
        time.sleep(0.5)
        small = bus.publisher("sim/joint_states")
        large = bus.publisher("sim/camera/rgb")
        pixels = image_bytes()
        raw_small = raw.publisher(RAW_KEYS["small"], express=True)
        raw_large = raw.publisher(RAW_KEYS["large"])
        small_size = wire_size(small, small_message(time.monotonic_ns(), count))
        large_size = wire_size(large, large_message(time.monotonic_ns(), count, pixels))
        filler_small, filler_large = b"x" * (small_size - 8), b"x" * (large_size - 8)

        send_ns: dict[str, list[int]] = {label: [] for label in RECEIVED}

        def timed(label: str, send: Callable[[int, int], None]) -> Callable[[int], None]:
            """``send(stamp_ns, i)``, noting how long the sender took from its stamp to the put's return."""

            def go(i: int) -> None:
                stamp = time.monotonic_ns()
                send(stamp, i)
                send_ns[label].append(time.monotonic_ns() - stamp)

            return go

        paced(
            count,
            timed("small", lambda stamp, i: small.publish(small_message(stamp, i))),
            timed("raw_small", lambda stamp, i: raw_small(struct.pack("<q", stamp) + filler_small)),
        )
        paced(
            count,
            timed("large", lambda stamp, i: large.publish(large_message(stamp, i, pixels))),
            timed("raw_large", lambda stamp, i: raw_large(struct.pack("<q", stamp) + filler_large)),
        )

        replied = threading.Event()
        round_trips: dict[str, list[int]] = {"typed": [], "raw": []}
        ping_size = len(ping_message(time.monotonic_ns(), 0, PING_GROUP).model_dump_json())
        if not ping:
            raise _SkipPing

        def on_pong(item) -> None:  # type: ignore[no-untyped-def]
            round_trips["typed"].append(time.monotonic_ns() - item.message.header.stamp_ns)
            replied.set()

        def on_raw_pong(payload: bytes) -> None:
            round_trips["raw"].append(time.monotonic_ns() - struct.unpack_from("<q", payload)[0])
            replied.set()

        bus.subscribe("cmd/joints/{group}", PONG_GROUP, callback=on_pong)
        cancel_raw_pong = raw.subscribe(RAW_PONG, on_raw_pong)
        ping = bus.publisher("cmd/joints/{group}", PING_GROUP)
        raw_ping = raw.publisher(RAW_PING, express=True)
        filler_ping = b"x" * (ping_size - 8)
        time.sleep(0.5)
        ping_pong(count, lambda i: raw_ping(struct.pack("<q", time.monotonic_ns()) + filler_ping), replied)
        ping_pong(count, lambda i: ping.publish(ping_message(time.monotonic_ns(), i, PING_GROUP)), replied)
        cancel_raw_pong()
        time.sleep(0.5)
    except _SkipPing:
        time.sleep(0.5)
    finally:
        sink.send_signal(signal.SIGTERM)
        try:
            sink.wait(timeout=30)
        except subprocess.TimeoutExpired:
            sink.kill()
        raw.close()
        bus.close()
    latencies: dict[str, list[int]] = json.loads(out.read_text())
    latencies["_sizes"] = [small_size, large_size, ping_size]
    latencies["rtt_typed"] = round_trips["typed"]
    latencies["rtt_raw"] = round_trips["raw"]
    latencies.update({f"send_{label}": values for label, values in send_ns.items()})
    return latencies


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--count", type=int, default=1000, help="messages per case, after 50 warm-up ones")
    parser.add_argument("--json", type=Path, default=RESULTS / "bus_latency.json")
    parser.add_argument(
        "--stall-repeats", type=int, default=2, help="runs with a stopped camera subscriber, alternated with plain ones"
    )
    parser.add_argument("--stage-runs", type=int, default=200, help="runs of each step timed alone (0: none)")
    parser.add_argument("--role", choices=["send", "receive", "stalled"], default="send", help=argparse.SUPPRESS)
    parser.add_argument("--out", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.role == "receive":
        receive(args.out)
        return 0
    if args.role == "stalled":
        stalled_subscriber()
        return 0
    import tempfile

    stages = stage_costs(args.stage_runs) if args.stage_runs else {}
    with tempfile.TemporaryDirectory() as tmp, router() as endpoint:
        latencies = run(args.count, endpoint, Path(tmp))
    # the stalled-subscriber comparison alternates plain and stalled runs, so both see the same
    # machine load on average; medians over the repeats of each condition are compared
    plain_runs, stalled_runs = [latencies], []
    for i in range(args.stall_repeats):
        with tempfile.TemporaryDirectory() as tmp, router() as endpoint:
            stalled_runs.append(run(args.count, endpoint, Path(tmp), stall=True))
        if i + 1 < args.stall_repeats:
            with tempfile.TemporaryDirectory() as tmp, router() as endpoint:
                plain_runs.append(run(args.count, endpoint, Path(tmp)))

    def median_of(runs: list[dict[str, list[int]]], label: str, key: str) -> float:
        return float(statistics.median(percentiles_us(r[label][WARMUP:])[key] for r in runs))

    stall_stats = {
        label: {f"{key}_us": median_of(stalled_runs, label, f"{key}_us") for key in ("p50", "p99")}
        | {f"plain_{key}_us": median_of(plain_runs, label, f"{key}_us") for key in ("p50", "p99")}
        for label in ("small", "large")
    }
    stall_lost = {label: max(args.count + WARMUP - len(r[label]) for r in stalled_runs) for label in ("small", "large")}
    small_size, large_size, ping_size = latencies.pop("_sizes")
    rtt = {label: latencies.pop(f"rtt_{label}") for label in ("typed", "raw")}
    send = {label: percentiles_us(latencies.pop(f"send_{label}")[WARMUP:]) for label in RECEIVED}
    stats = {label: percentiles_us(values[WARMUP:]) for label, values in latencies.items()}
    lost = {label: args.count + WARMUP - len(values) for label, values in latencies.items()}
    hot = {label: percentiles_us([v // 2 for v in values[WARMUP:]]) for label, values in rtt.items()}
    figures: dict[str, object] = {
        "small": stats["small"] | {"bytes": small_size, "lost": lost["small"]},
        "large": stats["large"] | {"bytes": large_size, "lost": lost["large"]},
        "raw_zenoh": {"small": stats["raw_small"], "large": stats["raw_large"]},
        "ratio_to_raw_p50": {
            "small": round(stats["small"]["p50_us"] / stats["raw_small"]["p50_us"], 2),
            "large": round(stats["large"]["p50_us"] / stats["raw_large"]["p50_us"], 2),
        },
        "ratio_to_raw_p99": {
            "small": round(stats["small"]["p99_us"] / stats["raw_small"]["p99_us"], 2),
            "large": round(stats["large"]["p99_us"] / stats["raw_large"]["p99_us"], 2),
        },
        "send_side": send,
        "hot_round_trip_half": {"typed": hot["typed"], "raw": hot["raw"], "bytes": ping_size},
        "stalled_subscriber": {
            label: stall_stats[label]
            | {
                "lost": stall_lost[label],
                "ratio_p50": round(stall_stats[label]["p50_us"] / stall_stats[label]["plain_p50_us"], 3),
                "ratio_p99": round(stall_stats[label]["p99_us"] / stall_stats[label]["plain_p99_us"], 3),
                "repeats": args.stall_repeats,
            }
            for label in ("small", "large")
        },
        "large_stage_costs_us": stages,
        "rate_hz": RATE_HZ,
        "targets": {"small_p50_us": TARGET_SMALL_P50_US, "small_p99_us": TARGET_SMALL_P99_US},
        "meets_targets": stats["small"]["p50_us"] <= TARGET_SMALL_P50_US
        and stats["small"]["p99_us"] <= TARGET_SMALL_P99_US,
    }
    rows = []
    for label, size in (("small", small_size), ("large", large_size)):
        typed, bare = stats[label], stats[f"raw_{label}"]
        rows.append(
            [
                f"{label} ({size} B)",
                f"{typed['p50_us']:.0f}",
                f"{typed['p99_us']:.0f}",
                f"{bare['p50_us']:.0f}",
                f"{bare['p99_us']:.0f}",
                f"{typed['p50_us'] / bare['p50_us']:.2f}",
                str(lost[label]),
            ]
        )
    print(
        f"one-way latency at {RATE_HZ:.0f} Hz through the router, {args.count} messages per case, typed and raw interleaved [µs]\n"
    )
    print(table(rows, ["message", "typed p50", "typed p99", "raw p50", "raw p99", "p50 ratio", "lost"]))
    print(
        f"\nback to back (ping-pong, round trip / 2, {ping_size} B): typed p50 {hot['typed']['p50_us']:.0f} µs, "
        f"p99 {hot['typed']['p99_us']:.0f} µs; raw p50 {hot['raw']['p50_us']:.0f} µs, p99 {hot['raw']['p99_us']:.0f} µs"
    )
    print(
        "sender, stamp to put returned (typed: building, validating, serialising) p50: "
        + ", ".join(f"{label} {send[label]['p50_us']:.0f} µs" for label in RECEIVED)
    )
    if stages:
        print("large message, each step alone, median µs: " + ", ".join(f"{k} {v:.0f}" for k, v in stages.items()))
    for label in ("small", "large"):
        st = figures["stalled_subscriber"][label]  # type: ignore[index]
        print(
            f"with a stopped subscriber on the camera key, {label}: p50 {st['p50_us']:.0f} µs "
            f"(x{st['ratio_p50']:.2f}), p99 {st['p99_us']:.0f} µs (x{st['ratio_p99']:.2f}), lost {st['lost']}"
        )
    print(
        f"\ntarget (small): p50 <= {TARGET_SMALL_P50_US:.0f} µs, p99 <= {TARGET_SMALL_P99_US:.0f} µs: "
        f"{'met' if figures['meets_targets'] else 'NOT met'}"
    )
    write_json(figures, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
