"""Recorder throughput: sustained MB/s for camera-sized messages and messages/s for small ones,
end to end through the router, with the loss counted from the file itself.

A publisher process sends pre-encoded messages as fast as it can (``large``: 320x240 rgb8
frames' bytes in ``CompressedImage`` messages on ``sim/camera/rgb``, 307 KB of JSON each, every frame different: a smooth
gradient that moves plus sensor-like noise, so compression sees realistic data; ``small``:
~300-byte ``JointState`` messages on ``sim/joint_states``) to ``surrogate record`` (the real
service, default settings: zstd level 1 chunks of 4 MB, 0.5 s flushes). When the publisher is done the recorder
is stopped with SIGINT; the rate is what is in the closed file divided by the time from the first
receive to the moment the recorder had written the last sample (its receive time plus the longest
queueing delay, ``max_lag_ns`` in the file's summary metadata: the recorder's backlog counts,
its idle wait for SIGINT does not), and ``lost`` is sent minus recorded. The in-process
figures (``McapRecording.write`` on the same payloads, no transport) show the writer's own
ceiling for each compression.

  python benchmarks/recorder_throughput.py [--large 600] [--small 50000] [--json PATH]
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _bus_harness import RESULTS, child_env, router, surrogate, table, write_json

TARGET_LARGE_MB_PER_S = 100.0
TARGET_SMALL_MSGS_PER_S = 20_000.0
IMAGE_W, IMAGE_H = 320, 240


def large_payloads(count: int) -> list[bytes]:
    import numpy as np

    from schemas.base import Header
    from schemas.foxglove import CompressedImage

    rng = np.random.default_rng(0)
    yy, xx = np.mgrid[0:IMAGE_H, 0:IMAGE_W]
    out = []
    for i in range(count):
        base = np.stack([(xx + 3 * i) % 256, (yy + i) % 256, (xx + yy) * 0.3], -1)
        frame = np.clip(base + rng.normal(0, 2, base.shape), 0, 255).astype(np.uint8)
        header = Header(stamp_ns=i * 66_666_667, frame_id="camera_optical", seq=i)
        out.append(
            CompressedImage(  # sim/camera/rgb's type; the bytes are a raw frame's, as before
                **CompressedImage.stamp_fields(header), format="jpeg", data=frame.tobytes()
            )
            .model_dump_json()
            .encode()
        )
    return out


def small_payloads(count: int) -> list[bytes]:
    from schemas.base import Header
    from schemas.robot import JointState

    names = ["neck_pitch", "neck_roll", "neck_yaw", "torso_yaw", "torso_roll"]
    return [
        JointState(
            header=Header(stamp_ns=i * 5_000_000, frame_id="root_link", seq=i),
            name=names,
            position=[1e-4 * i, -2e-4 * i, 3e-4 * i, 0.01, -0.02],
            velocity=[0.1, 0.2, 0.3, 0.4, 0.5],
            effort=[1.0, 2.0, 3.0, 4.0, float(i % 100)],
        )
        .model_dump_json()
        .encode()
        for i in range(count)
    ]


KINDS = {"large": ("sim/camera/rgb", large_payloads), "small": ("sim/joint_states", small_payloads)}


# -- publisher (child process) ------------------------------------------------------------------
def publish(kind: str, count: int) -> None:
    from schemas.registry import topic
    from services.bus import open_bus
    from services.config import BusConfig

    name, make = KINDS[kind]
    payloads = make(count)
    with open_bus(
        BusConfig(connect=(os.environ["SURROGATE_CONNECT"],), block_latest=True)
    ) as bus:  # the recorder, not the link, is measured
        t = topic(name)
        key = t.key(bus.namespace)
        bus.put_raw(key, payloads[0], t)  # declares the publisher before the clock starts
        time.sleep(0.5)
        start = time.perf_counter()
        for payload in payloads[1:]:
            bus.put_raw(key, payload, t)
        elapsed = time.perf_counter() - start
        print(f"SENT {count} {elapsed:.6f}", flush=True)
        time.sleep(0.5)


# -- one end-to-end case --------------------------------------------------------------------------
def end_to_end(kind: str, count: int, endpoint: str, tmp: Path, compression: str = "zstd") -> dict[str, float]:
    from mcap.reader import make_reader

    from schemas.registry import topic
    from services.bus import open_bus
    from services.config import BusConfig

    out = tmp / f"{kind}.mcap"
    env = child_env(endpoint)
    recorder = subprocess.Popen(surrogate("record", "--out", str(out), "--compression", compression), env=env)
    with open_bus(BusConfig(connect=(endpoint,))) as bus:
        deadline = time.monotonic() + 30
        while "recorder" not in bus.alive_services(timeout=0.5):
            if time.monotonic() > deadline:
                raise RuntimeError("the recorder did not come up")
        progress: list[int] = [0]
        bus.subscribe(
            "diag/{service}",
            "recorder",
            callback=lambda item: progress.append(int(item.message.detail.split(": ")[1].split()[0])),
        )  # type: ignore[attr-defined]
        sender = subprocess.run(
            [sys.executable, __file__, "--role", "publish", "--kind", kind, "--count", str(count)],
            env=env,
            capture_output=True,
            text=True,
            timeout=600,
        )
        if sender.returncode != 0:
            raise RuntimeError(sender.stderr)
        # stop the recorder only once it has everything: on a loaded machine it can be seconds
        # behind the publisher, and what is still in flight when it stops is not "received"
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            seen = progress[-1]
            time.sleep(2.5)  # the heartbeat comes once a second
            if seen >= count and progress[-1] - seen <= 3:  # only its own heartbeats still arrive
                break
    send_s = float(sender.stdout.split("SENT", 1)[1].split()[1])
    recorder.send_signal(signal.SIGINT)
    recorder.wait(timeout=600)
    key = topic(KINDS[kind][0]).key()
    recorded, payload_bytes, first_ns, last_ns = 0, 0, None, 0
    with open(out, "rb") as stream:
        reader = make_reader(stream)
        for _, _, message in reader.iter_messages(topics=[key]):
            recorded += 1
            payload_bytes += len(message.data)
            first_ns = message.log_time if first_ns is None else first_ns
            last_ns = message.log_time
        summary = next(m.metadata for m in reader.iter_metadata() if m.name == "surrogate.recording_summary")
    assert first_ns is not None, "nothing was recorded"
    # from the first receive to the moment the recorder had written the last one: its receive time plus the
    # longest queueing delay the writer had (the idle wait before SIGINT and the shutdown do not count)
    span_s = (last_ns + int(summary["max_lag_ns"]) - first_ns) * 1e-9
    return {
        "sent": count,
        "recorded": recorded,
        "lost": count - recorded,
        "payload_mb": payload_bytes / 1e6,
        "send_s": send_s,
        "receive_s": (last_ns - first_ns) * 1e-9,
        "first_receive_to_last_write_s": span_s,
        "max_writer_lag_s": int(summary["max_lag_ns"]) * 1e-9,
        "mb_per_s": payload_bytes / 1e6 / span_s,
        "msgs_per_s": recorded / span_s,
        "file_mb": out.stat().st_size / 1e6,
    }


def in_process(kind: str, count: int, tmp: Path, compression: str) -> dict[str, float]:
    """The writer alone: validation, MCAP records, compression, disk; no transport."""
    from schemas.registry import topic
    from services.recorder.writer import McapRecording, WriterSettings

    name, make = KINDS[kind]
    payloads = make(count)
    key = topic(name).key()
    path = tmp / f"{kind}_{compression}.mcap"
    rec = McapRecording(path, "surrogate", {}, WriterSettings(compression=compression))  # type: ignore[arg-type]
    start = time.perf_counter()
    for i, payload in enumerate(payloads):
        rec.write(key, payload, i)
    rec.close()
    elapsed = time.perf_counter() - start
    size = sum(map(len, payloads))
    return {"mb_per_s": size / 1e6 / elapsed, "msgs_per_s": count / elapsed, "ratio": path.stat().st_size / size}


def _median_run(runs: list[dict[str, float]], by: str) -> dict[str, float]:
    return sorted(runs, key=lambda r: r[by])[len(runs) // 2]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--large", type=int, default=600, help="camera frames to send")
    parser.add_argument("--small", type=int, default=50_000, help="small messages to send")
    parser.add_argument("--json", type=Path, default=RESULTS / "recorder_throughput.json")
    parser.add_argument("--compression", default="zstd", help="the recorder's --compression (zstd, lz4, none)")
    parser.add_argument("--repeat", type=int, default=3, help="end-to-end runs per case; the median is reported")
    parser.add_argument("--role", choices=["bench", "publish"], default="bench", help=argparse.SUPPRESS)
    parser.add_argument("--kind", choices=sorted(KINDS), help=argparse.SUPPRESS)
    parser.add_argument("--count", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.role == "publish":
        publish(args.kind, args.count)
        return 0
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        runs: dict[str, list[dict[str, float]]] = {"large": [], "small": []}
        with router() as endpoint:
            for _ in range(args.repeat):
                runs["large"].append(end_to_end("large", args.large, endpoint, tmp, args.compression))
                runs["small"].append(end_to_end("small", args.small, endpoint, tmp, args.compression))
        large = _median_run(runs["large"], "mb_per_s")
        small = _median_run(runs["small"], "msgs_per_s")
        lost_total = sum(r["lost"] for rs in runs.values() for r in rs)
        writer = {
            f"{kind}_{c}": in_process(kind, n, tmp, c)
            for kind, n in (("large", min(args.large, 200)), ("small", min(args.small, 20_000)))
            for c in ("zstd", "lz4", "none")
        }
    figures: dict[str, object] = {
        "large_mb_per_s": round(large["mb_per_s"], 1),
        "small_msgs_per_s": round(small["msgs_per_s"]),
        "lost": int(lost_total),
        "compression": args.compression,
        "zstd_level": 1,
        "large": {k: round(v, 3) for k, v in large.items()},
        "small": {k: round(v, 3) for k, v in small.items()},
        "runs": {
            kind: [round(r["mb_per_s"] if kind == "large" else r["msgs_per_s"], 1) for r in rs]
            for kind, rs in runs.items()
        },
        "runs_lost": {kind: [int(r["lost"]) for r in rs] for kind, rs in runs.items()},
        "writer_only": {k: {m: round(v, 3) for m, v in d.items()} for k, d in writer.items()},
        "targets": {"large_mb_per_s": TARGET_LARGE_MB_PER_S, "small_msgs_per_s": TARGET_SMALL_MSGS_PER_S, "lost": 0},
        "meets_targets": large["mb_per_s"] >= TARGET_LARGE_MB_PER_S
        and small["msgs_per_s"] >= TARGET_SMALL_MSGS_PER_S
        and lost_total == 0,
    }
    rows = [
        [
            "large (307 KB raw frame)",
            f"{large['sent']:.0f}",
            f"{large['lost']:.0f}",
            f"{large['mb_per_s']:.1f} MB/s",
            f"{large['msgs_per_s']:.0f} msg/s",
            f"{large['payload_mb'] / large['send_s']:.0f} MB/s",
        ],
        [
            "small (~300 B JointState)",
            f"{small['sent']:.0f}",
            f"{small['lost']:.0f}",
            f"{small['payload_mb'] / small['first_receive_to_last_write_s']:.1f} MB/s",
            f"{small['msgs_per_s']:.0f} msg/s",
            f"{small['sent'] / small['send_s']:.0f} msg/s",
        ],
    ]
    print(
        f"recorder end to end (publisher process -> router -> surrogate record -> closed MCAP), median of {args.repeat} runs\n"
    )
    print(table(rows, ["messages", "sent", "lost", "recorded", "recorded", "publisher sent"]))
    print("\nwriter alone (validate + MCAP + compression + disk), by chunk compression (zstd at level 1)\n")
    wrows = [
        [k, f"{d['mb_per_s']:.0f} MB/s", f"{d['msgs_per_s']:.0f} msg/s", f"{d['ratio']:.2f}"] for k, d in writer.items()
    ]
    print(table(wrows, ["case", "throughput", "rate", "file/payload"]))
    print(
        f"\nall runs: large {figures['runs']['large']} MB/s, small {figures['runs']['small']} msg/s, lost {lost_total} in all"
    )  # type: ignore[index]
    print(
        f"\ntargets: >= {TARGET_LARGE_MB_PER_S:.0f} MB/s large, >= {TARGET_SMALL_MSGS_PER_S:.0f} msg/s small, 0 lost: "
        f"{'met' if figures['meets_targets'] else 'NOT met'}"
    )
    write_json(figures, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
