"""What the demo stack costs on this machine: its real-time factor and each service's CPU.

Runs the services of ``compose/demo.yaml`` (sim, camera, ui, eeg, ssvep, user, with the router and
the recorder) in real time on the experiment harness for ``--seconds`` of wall time, then reads:

- ``real_time_factor``: sim seconds per wall second over the run, from the recording (the first
  and last ``sim/clock`` stamps against their receive times);
- ``cpu_percent.<service>``: CPU time (user + system, from ``/proc``) per wall second, in % of
  one core, over the same interval; ``cpu_percent_total`` for the whole stack (2 cores = 200 %);
- ``camera_fps``: head camera frames per wall second that reached the recording.

``--without camera`` (repeatable) leaves services out, to see what one costs.

    python benchmarks/stack_rtf.py [--seconds 30] [--without camera] [--json PATH]
"""

from __future__ import annotations

import argparse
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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=30.0, help="wall seconds measured, after start-up")
    parser.add_argument("--without", action="append", default=[], help="leave this service out (repeatable)")
    parser.add_argument("--json", type=Path, default=RESULTS / "stack_rtf.json")
    args = parser.parse_args(argv)

    from schemas.foxglove import RawImage
    from schemas.robot import Clock
    from services.experiments.harness import RunContext, RunSpec, read_recording, run_stack
    from services.supervisor.stack import load_stack, select

    stack = select(load_stack(REPO / "compose" / "demo.yaml"), [], ["router", "recorder", *args.without])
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
            env={"SCENARIO": "compose/scenarios/bci_directions.yaml"},
        )
        print(f"demo stack without {args.without or 'nothing'} in real time for {args.seconds:g} s ...", flush=True)
        outcome = run_stack(spec, measure, progress_every_s=10.0)
        clocks = [(r.log_time_ns, r.message.header.stamp_ns) for r in read_recording(outcome.recording, types=(Clock,))]  # type: ignore[attr-defined]
        images = read_recording(outcome.recording, types=(RawImage,))
        frames = sum(1 for r in images if r.message.encoding == "rgb8")  # type: ignore[attr-defined]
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
        "load_average_1min": os.getloadavg()[0],
    }
    print(table([[n, f"{v:.1f}"] for n, v in sorted(cpu.items(), key=lambda kv: -kv[1])], ["service", "CPU %"]))
    print(
        f"\nreal-time factor {rtf:.3f}, camera {figures['camera_fps']} fps, stack CPU {figures['cpu_percent_total']} %"
    )
    write_json(figures, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
