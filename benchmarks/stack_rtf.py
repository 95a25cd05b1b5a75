"""What the demo stack costs on this machine: its real-time factor and each service's CPU.

Runs the services of ``compose/demo.yaml`` (sim, camera, ui, eeg, ssvep, user, with the router and
the recorder) in real time on the experiment harness for ``--seconds`` of wall time, then reads:

- ``real_time_factor``: sim seconds per wall second over the run, from the recording (the first
  and last ``sim/clock`` stamps against their receive times);
- ``cpu_percent.<service>``: CPU time (user + system, from ``/proc``) per wall second, in % of
  one core, over the same interval; ``cpu_percent_total`` for the whole stack (2 cores = 200 %);
- ``camera_fps``: head camera frames per wall second that reached the recording (before the
  demo stack's decimation: the camera's own rate, from the recorder's count of what it left out);
- ``recorded_mb_per_s``: the file's size per second of its log time, with the recorder flags of
  ``compose/demo.yaml`` (its ``--decimate``), and ``recorded_mb_per_s_by_key``: each key's
  message bytes before chunk compression.

``--without camera`` (repeatable) leaves services out, to see what one costs.

    python benchmarks/stack_rtf.py [--seconds 30] [--without camera] [--json PATH]
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _bus_harness import REPO, RESULTS, table, write_json

TICKS_PER_S = os.sysconf("SC_CLK_TCK")


def _children(pid: int) -> list[int]:
    out: list[int] = []
    try:
        for task in os.listdir(f"/proc/{pid}/task"):
            with open(f"/proc/{pid}/task/{task}/children") as f:
                out += [int(c) for c in f.read().split()]
    except OSError:  # gone meanwhile
        pass
    return out


def cpu_seconds(pid: int) -> float:
    """CPU seconds of ``pid`` and of its live descendants (a service's worker processes, such as
    vision's heavy detectors, are its cost too)."""
    total = 0.0
    for p in [pid, *_children(pid)]:
        try:
            with open(f"/proc/{p}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        total += (int(fields[11]) + int(fields[12])) / TICKS_PER_S  # utime, stime
        if p != pid:
            total += sum(cpu_seconds(c) for c in _children(p))
    return total


def demo_recorder_flags(command: list[str]) -> tuple[str, ...]:
    """The ``--decimate`` flags of the demo stack's recorder command (the rest is the harness's)."""
    flags: list[str] = []
    for flag, value in itertools.pairwise(command):
        if flag == "--decimate":
            flags += [flag, value]
    return tuple(flags)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=30.0, help="wall seconds measured, after start-up")
    parser.add_argument("--without", action="append", default=[], help="leave this service out (repeatable)")
    parser.add_argument("--json", type=Path, default=RESULTS / "stack_rtf.json")
    args = parser.parse_args(argv)

    from mcap.reader import make_reader

    from schemas.registry import topic
    from schemas.robot import Clock
    from services.experiments.harness import RunContext, RunSpec, read_recording, run_stack
    from services.supervisor.stack import load_stack, select

    demo = load_stack(REPO / "compose" / "demo.yaml")
    recorder_args = demo_recorder_flags(demo.services["recorder"].command)
    stack = select(demo, [], ["router", "recorder", *args.without])
    services = {name: spec for name, spec in stack.services.items()}
    samples: dict[str, tuple[float, float]] = {}
    window: dict[str, float] = {}

    def measure(ctx: RunContext) -> bool:
        now = time.monotonic()
        if "start" not in window:
            window["start"] = now
            for name, m in ctx.supervisor.managed.items():
                samples[name] = (cpu_seconds(m.process.pid), 0.0) if m.process.pid else (0.0, 0.0)
            return False
        if now - window["start"] < args.seconds:
            return False
        window["end"] = now
        for name, m in ctx.supervisor.managed.items():
            if m.process.pid:
                samples[name] = (samples[name][0], cpu_seconds(m.process.pid))
        return True

    with tempfile.TemporaryDirectory() as tmp:
        spec = RunSpec(
            name="demo_stack",
            services=services,
            out_dir=Path(tmp),
            lockstep=False,
            recorder_args=recorder_args,
            env={"SCENARIO": "compose/scenarios/bci_directions.yaml"},
        )
        print(f"demo stack without {args.without or 'nothing'} in real time for {args.seconds:g} s ...", flush=True)
        outcome = run_stack(spec, measure, progress_every_s=10.0)
        clocks = [(r.log_time_ns, r.message.header.stamp_ns) for r in read_recording(outcome.recording, types=(Clock,))]  # type: ignore[attr-defined]
        rgb_topic = topic("sim/camera/rgb").name
        frames = sum(1 for _ in read_recording(outcome.recording, {rgb_topic}))
        with open(outcome.recording, "rb") as stream:
            reader = make_reader(stream)
            summary = {m.name: dict(m.metadata) for m in reader.iter_metadata()}["surrogate.recording_summary"]
            stats = reader.get_summary()
            assert stats is not None and stats.statistics is not None
            span_s = (stats.statistics.message_end_time - stats.statistics.message_start_time) * 1e-9
            key_bytes: dict[str, int] = {}
            for _, channel, message in reader.iter_messages():
                key_bytes[channel.topic] = key_bytes.get(channel.topic, 0) + len(message.data)
        frames += sum(
            n for key, n in json.loads(summary.get("decimated_per_key", "{}")).items() if key.endswith(rgb_topic)
        )
        recorded_mb_per_s = outcome.recording.stat().st_size / span_s / 1e6
    wall = window["end"] - window["start"]
    (w0, s0), (w1, s1) = clocks[0], clocks[-1]
    rtf = (s1 - s0) / (w1 - w0)
    cpu = {name: round(100 * (b - a) / wall, 1) for name, (a, b) in samples.items() if b}
    figures: dict[str, object] = {
        "seconds": args.seconds,
        "without": args.without,
        "real_time_factor": round(rtf, 3),
        "camera_fps": round(frames / ((w1 - w0) * 1e-9), 2),
        "cpu_percent": cpu,
        "cpu_percent_total": round(sum(cpu.values()), 1),
        "recorder_args": list(recorder_args),
        "recorded_mb_per_s": round(recorded_mb_per_s, 3),
        "recorded_mb_per_s_by_key": {
            k: round(b / span_s / 1e6, 3)
            for k, b in sorted(key_bytes.items(), key=lambda kv: -kv[1])
            if b / span_s > 1e4
        },
        "load_average_1min": os.getloadavg()[0],
    }
    print(table([[n, f"{v:.1f}"] for n, v in sorted(cpu.items(), key=lambda kv: -kv[1])], ["service", "CPU %"]))
    print(
        f"\nreal-time factor {rtf:.3f}, camera {figures['camera_fps']} fps, stack CPU {figures['cpu_percent_total']} %, "
        f"recording {recorded_mb_per_s:.2f} MB/s"
    )
    write_json(figures, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
