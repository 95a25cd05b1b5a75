"""How late a 200 Hz loop wakes when CPU-bound processes share its cores, by their priority.

The sim's loop sleeps until each 5 ms deadline and then works ~0.5 ms; the camera renders with
Mesa's llvmpipe, whose threads keep both cores busy during a frame. This measures the mechanism
alone: a sleeper process (absolute deadlines every ``--period-ms``, ``--work-ms`` of work after
each) beside ``--hogs`` processes spinning on the CPU, for each way of lowering the hogs
(niceness 0, 5, 19, ``SCHED_IDLE``) and with or without a short time slice requested by the
sleeper (:func:`services.cpu_priority.request_short_slice`). Variants alternate over
``--rounds``; the figures are medians over rounds of each run's wake-up lateness p50/p99/max.

    python benchmarks/wakeup_latency.py [--seconds 4] [--rounds 3] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _bus_harness import REPO, RESULTS, write_json

DEFAULT_JSON = RESULTS / "wakeup_latency.json"
HOGS = {"nice0": (0, False), "nice5": (5, False), "nice19": (19, False), "idle": (0, True)}
SLICES_MS = (0.0, 0.5)


def hog(niceness: int, idle: bool) -> None:
    from services.cpu_priority import lower_priority

    lower_priority(niceness, idle)
    x = 0
    while True:
        x = (x * 1103515245 + 12345) & 0xFFFFFFFF


def sleeper(seconds: float, period_ms: float, work_ms: float, slice_ms: float) -> list[float]:
    """Wake-up lateness [ms] of each period."""
    from services.cpu_priority import request_short_slice

    if slice_ms:
        request_short_slice(slice_ms * 1e-3)
    period, work = period_ms * 1e-3, work_ms * 1e-3
    n = round(seconds / period)
    late: list[float] = []
    deadline = time.monotonic() + period
    for _ in range(n):
        delay = deadline - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        late.append((time.monotonic() - deadline) * 1e3)
        end = time.perf_counter() + work
        while time.perf_counter() < end:
            pass
        deadline += period
    return late


def one_run(hog_name: str, slice_ms: float, args: argparse.Namespace) -> dict[str, float]:
    me = [sys.executable, str(Path(__file__).resolve())]
    niceness, idle = HOGS[hog_name]
    hog_argv = [*me, "--role", "hog", "--niceness", str(niceness)] + (["--idle"] if idle else [])
    hogs = [subprocess.Popen(hog_argv, cwd=REPO) for _ in range(args.hogs)]
    try:
        time.sleep(0.3)  # the hogs are up and spinning
        out = subprocess.run(
            [*me, "--role", "sleeper", "--seconds", str(args.seconds), "--slice-ms", str(slice_ms),
             "--period-ms", str(args.period_ms), "--work-ms", str(args.work_ms)],
            cwd=REPO, capture_output=True, text=True, check=True,
        )  # fmt: skip
    finally:
        for p in hogs:
            p.kill()
            p.wait()
    late = json.loads(out.stdout)[20:]  # skip the start
    q = statistics.quantiles(late, n=100)
    return {"p50": statistics.median(late), "p99": q[98], "max": max(late)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=4.0, help="length of each sleeper run")
    parser.add_argument("--rounds", type=int, default=3, help="rounds over all variants (alternated)")
    parser.add_argument("--hogs", type=int, default=os.cpu_count() or 2, help="CPU-bound processes")
    parser.add_argument("--period-ms", type=float, default=5.0)
    parser.add_argument("--work-ms", type=float, default=0.5)
    parser.add_argument("--json", type=Path, default=DEFAULT_JSON, help=f"where to write the figures ({DEFAULT_JSON})")
    parser.add_argument("--role", choices=["bench", "hog", "sleeper"], default="bench", help=argparse.SUPPRESS)
    parser.add_argument("--niceness", type=int, default=0, help=argparse.SUPPRESS)
    parser.add_argument("--idle", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--slice-ms", type=float, default=0.0, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.role == "hog":
        hog(args.niceness, args.idle)
        return 0
    if args.role == "sleeper":
        print(json.dumps(sleeper(args.seconds, args.period_ms, args.work_ms, args.slice_ms)))
        return 0
    runs: dict[str, list[dict[str, float]]] = {}
    for r in range(args.rounds):
        for hog_name in HOGS:
            for slice_ms in SLICES_MS:
                name = f"hogs_{hog_name}_slice_{slice_ms:g}ms"
                runs.setdefault(name, []).append(one_run(hog_name, slice_ms, args))
                print(f"round {r + 1}: {name:<28} " + " ".join(f"{k} {v:7.3f}" for k, v in runs[name][-1].items()),
                      flush=True)  # fmt: skip
    figures: dict[str, object] = {
        "wake_lateness_ms": {
            name: {k: round(statistics.median(x[k] for x in rows), 3) for k in ("p50", "p99", "max")}
            for name, rows in runs.items()
        },
        "hogs": args.hogs,
        "period_ms": args.period_ms,
        "work_ms": args.work_ms,
        "load_average_at_end": round(os.getloadavg()[0], 1),
        "runs": runs,
    }
    print(f"\n{'variant':<30}{'p50 ms':>9}{'p99 ms':>9}{'max ms':>9}")
    for name, v in figures["wake_lateness_ms"].items():  # type: ignore[union-attr]
        print(f"{name:<30}{v['p50']:>9}{v['p99']:>9}{v['max']:>9}")
    write_json(figures, args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
