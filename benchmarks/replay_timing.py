"""How closely ``surrogate replay`` keeps each message's place in time, over the real router.

The recorder process records 300 messages of three keys sent at uneven 5-15 ms gaps; ``surrogate
replay`` puts them back at ``--rate 1`` and ``--rate 2`` to a subscriber process. Figures, per
rate: the timing error of every arrival against its recorded (scaled) place in time, a constant
latency removed (p50, p99, max [ms]), and replay's own report of its latest send. Targets: every
send within 5 ms of schedule, 99 % of arrivals within 5 ms. A wall-clock measure, so a benchmark
(a test could not keep it with CPU burners beside it); it reuses the pipeline of
``tests/test_replay_wire.py``.

    python benchmarks/replay_timing.py [--json PATH]
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from _bus_harness import RESULTS, child_env, router, write_json

TARGET_MS = 5.0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", type=Path, default=RESULTS / "replay_timing.json")
    args = parser.parse_args(argv)
    from test_replay_wire import N, record, recorded_log_times, replay, timing

    from services.config import BusConfig

    figures: dict[str, object] = {"messages": N, "target_ms": TARGET_MS}
    with tempfile.TemporaryDirectory() as tmp_name, router() as endpoint:
        tmp = Path(tmp_name)
        env = {**child_env(endpoint), "SURROGATE_LOG": "INFO"}  # replay reports its lateness at INFO
        recording = tmp / "source.mcap"
        record(env, recording, tmp)
        log_ns = recorded_log_times(recording)
        for rate in (1.0, 2.0):
            received = replay(env, BusConfig(connect=(endpoint,)), recording, rate, tmp)
            t = timing(received, log_ns, rate)
            late = re.findall(r"latest send ([0-9.]+) ms behind schedule", (tmp / f"replay_{rate}.log").read_text())
            figures[f"rate_{rate:g}"] = {
                "arrival_error_ms_p50": round(t["p50_s"] * 1e3, 3),
                "arrival_error_ms_p99": round(t["p99_s"] * 1e3, 3),
                "arrival_error_ms_max": round(t["max_s"] * 1e3, 3),
                "latest_send_behind_ms": float(late[-1]) if late else None,
                "duration_s": round(t["duration_s"], 4),
                "expected_duration_s": round(t["expected_duration_s"], 4),
            }
    print(f"{'rate':<6}{'p50 ms':>9}{'p99 ms':>9}{'max ms':>9}{'send late ms':>14}")
    for rate in (1, 2):
        f = figures[f"rate_{rate}"]
        assert isinstance(f, dict)
        print(f"{rate:<6}{f['arrival_error_ms_p50']:>9}{f['arrival_error_ms_p99']:>9}{f['arrival_error_ms_max']:>9}"
              f"{f['latest_send_behind_ms']!s:>14}")  # fmt: skip
    write_json(figures, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
