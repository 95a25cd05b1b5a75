"""Where the CPU of ``benchmarks/foxglove_bridge.py``'s processes goes: per-thread CPU time read
from ``/proc/<pid>/task/*/stat`` (utime + stime) before and after a latency run.

Threads are grouped by their kernel name (``comm``): Zenoh's and the Foxglove SDK's Rust runtimes
name theirs (``rx-0``, ``tx-0``, ``net-0``, ``tokio-runtime-w``, ...); Python threads all carry
the interpreter's name, except the main thread (tid = pid), which is reported as ``main`` (the
bridge's forwarding loop runs there).
"""

from __future__ import annotations

import os
import re
from collections import Counter
from pathlib import Path

_TICKS_PER_S = os.sysconf("SC_CLK_TCK")
_DIGITS = re.compile(r"\d+")


def _task_ticks(pid: int) -> dict[int, tuple[str, int]]:
    """tid → (thread name, utime + stime in clock ticks) of every live thread of ``pid``."""
    out: dict[int, tuple[str, int]] = {}
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            stat = (task / "stat").read_text()
        except OSError:  # the thread ended meanwhile
            continue
        name = stat[stat.index("(") + 1 : stat.rindex(")")]
        fields = stat[stat.rindex(")") + 2 :].split()
        out[int(task.name)] = (name, int(fields[11]) + int(fields[12]))
    return out


class CpuSnapshot:
    """Per-thread CPU of some processes now; ``since(earlier)`` gives seconds per process and
    thread group spent in between (threads born in between count from zero)."""

    def __init__(self, pids: dict[str, int]) -> None:
        self.pids = pids
        self.ticks = {label: _task_ticks(pid) if Path(f"/proc/{pid}").exists() else {} for label, pid in pids.items()}

    def since(self, earlier: CpuSnapshot) -> dict[str, dict[str, float]]:
        figures: dict[str, dict[str, float]] = {}
        for label, pid in self.pids.items():
            before = earlier.ticks.get(label, {})
            groups: Counter[str] = Counter()
            for tid, (name, ticks) in self.ticks[label].items():
                spent = ticks - before.get(tid, (name, 0))[1]
                groups["main" if tid == pid else _DIGITS.sub("N", name)] += spent
            total = sum(groups.values())
            figures[label] = {"total_s": round(total / _TICKS_PER_S, 2)} | {
                name: round(t / _TICKS_PER_S, 2) for name, t in groups.most_common() if t
            }
        return figures


def router_pid(endpoint: str) -> int | None:
    """The pid of the ``surrogate router`` listening on ``endpoint`` (a child of this benchmark)."""
    needle = f"router\0--listen\0{endpoint}".encode()
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            if needle in (proc / "cmdline").read_bytes():
                return int(proc.name)
        except OSError:
            continue
    return None
