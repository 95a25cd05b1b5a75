"""Where the sim loop's wall time goes, per state period: an instrument for late ticks.

Each state period (5 ms of sim time) the loop sleeps until its wall-clock deadline, applies the
commands that came in, steps physics (two 2.5 ms steps) and publishes. :class:`TickTiming`
records, per period, how late the loop woke against its deadline and how much of that lateness
the kernel counted as *run-queue wait* (runnable but not running: another process had the CPU,
``/proc/thread-self/schedstat``), so the rest is the timer and the GIL (another thread of this
process held it); then the time to drain commands, step physics and publish. ``summary`` gives
the breakdown of the late periods (those whose joint states left more than ``late_gap_ms`` after
the previous ones) beside the median period. ``surrogate sim --tick-timing-out PATH`` writes it.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np

FIELDS = (
    "deadline_ns",  # wall (monotonic) time the pacer slept until; 0 when it did not sleep
    "wake_ns",  # when the loop ran again after the sleep (or started the period without one)
    "sleep_run_wait_ns",  # run-queue wait of the loop thread between going to sleep and waking
    "drain_ns",  # applying the queued commands (both steps)
    "physics_ns",  # physics steps and grasp updates
    "publish_ns",  # serialising and publishing what was due (joint states, tf, ...)
    "work_run_wait_ns",  # run-queue wait of the loop thread while it worked (after the wake-up)
    "state_out_ns",  # when this period's joint states were handed to the bus
)


def _schedstat_reader() -> int | None:
    try:
        return os.open("/proc/thread-self/schedstat", os.O_RDONLY)
    except OSError:  # not Linux, or /proc not mounted: run-queue wait is then reported as 0
        return None


class TickTiming:
    """Per-period timing of the loop thread; the methods are called in loop order."""

    def __init__(self, capacity: int = 1 << 20) -> None:
        self._fd = _schedstat_reader()
        self._rows: list[tuple[int, ...]] = []
        self._capacity = capacity
        self._current = dict.fromkeys(FIELDS, 0)
        self._sleep_wait0 = 0
        self._work_wait0 = 0

    def run_wait_ns(self) -> int:
        """The loop thread's total run-queue wait so far [ns] (schedstat's second field)."""
        if self._fd is None:
            return 0
        return int(os.pread(self._fd, 64, 0).split()[1])

    def before_sleep(self) -> None:
        self._sleep_wait0 = self.run_wait_ns()

    def woke(self, deadline_ns: int) -> None:
        """The pacer returned; ``deadline_ns`` is what it slept until (0: it did not sleep)."""
        now = time.monotonic_ns()
        wait = self.run_wait_ns()
        c = self._current
        c["deadline_ns"], c["wake_ns"] = deadline_ns, now
        c["sleep_run_wait_ns"] = wait - self._sleep_wait0
        self._work_wait0 = wait

    def add(self, field: str, ns: int) -> None:
        self._current[field] += ns

    def state_out(self) -> None:
        self._current["state_out_ns"] = time.monotonic_ns()

    def end_period(self) -> None:
        c = self._current
        c["work_run_wait_ns"] = self.run_wait_ns() - self._work_wait0
        if len(self._rows) < self._capacity:
            self._rows.append(tuple(c[f] for f in FIELDS))
        self._current = dict.fromkeys(FIELDS, 0)

    def table(self) -> dict[str, np.ndarray]:
        a = np.array(self._rows, dtype=np.int64).reshape(-1, len(FIELDS))
        return {f: a[:, i] for i, f in enumerate(FIELDS)}

    def summary(self, late_gap_ms: float = 7.5, skip: int = 200) -> dict[str, object]:
        """Gaps between consecutive joint states leaving the loop, and for the late ones (gap above
        ``late_gap_ms``) the mean of each part against the median period; the first ``skip``
        periods (start-up; at most a fifth of the run) are left out."""
        t = self.table()
        skip = min(skip, len(t["state_out_ns"]) // 5)
        t = {k: v[skip:] for k, v in t.items()}
        if len(t["state_out_ns"]) < 3:
            return {"periods": len(t["state_out_ns"])}
        gaps = np.diff(t["state_out_ns"]) * 1e-6
        slept = t["deadline_ns"] > 0
        lateness = np.where(slept, t["wake_ns"] - t["deadline_ns"], 0) * 1e-6
        parts = {
            "wake_lateness_ms": lateness,
            "of_which_run_queue_ms": np.where(slept, t["sleep_run_wait_ns"], 0) * 1e-6,
            "drain_ms": t["drain_ns"] * 1e-6,
            "physics_ms": t["physics_ns"] * 1e-6,
            "publish_ms": t["publish_ns"] * 1e-6,
            "work_run_queue_ms": t["work_run_wait_ns"] * 1e-6,
        }
        late = np.flatnonzero(gaps > late_gap_ms) + 1  # the period whose state left late

        def describe(idx: np.ndarray) -> dict[str, float]:
            return {k: round(float(np.mean(v[idx])), 3) for k, v in parts.items()} if len(idx) else {}

        # a late state can also come from the period before running long (no sleep left)
        before = late - 1
        return {
            "periods": int(len(gaps) + 1),
            "state_gap_ms_p50": round(float(np.percentile(gaps, 50)), 3),
            "state_gap_ms_p99": round(float(np.percentile(gaps, 99)), 3),
            "state_gap_ms_max": round(float(gaps.max()), 3),
            "late_gap_ms": late_gap_ms,
            "late_periods": len(late),
            "median_period": {k: round(float(np.median(v)), 3) for k, v in parts.items()},
            "late_period_mean": describe(late),
            "period_before_late_mean": describe(before),
            "wake_lateness_ms_p99": round(float(np.percentile(lateness[slept], 99)), 3) if slept.any() else 0.0,
            "late_periods_mostly_run_queue": int(
                np.sum(
                    parts["of_which_run_queue_ms"][late] + parts["work_run_queue_ms"][late]
                    >= 0.5 * (gaps[late - 1] - 5.0)
                )
            ),
        }

    def write(self, path: str | Path) -> None:
        out = {"summary": self.summary(), "periods": {k: v.tolist() for k, v in self.table().items()}}
        Path(path).write_text(json.dumps(out) + "\n")

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
