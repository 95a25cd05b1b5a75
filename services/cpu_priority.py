"""CPU scheduling hints a service gives about itself, none of which needs a privilege (Linux).

- :func:`lower_priority`: a process that may be late by a few milliseconds (a 15 Hz renderer)
  yields the CPU to one that may not (the 200 Hz physics loop): a higher niceness, or
  ``SCHED_IDLE`` (runs only on a CPU nothing else wants). Applied to every thread of the process:
  on Linux niceness and policy are per thread, so ``os.nice`` alone leaves Zenoh's threads, and
  any other thread started before it, at the default.
- :func:`request_short_slice`: a loop that sleeps most of its period and must run the moment it
  wakes asks the scheduler (EEVDF, Linux 6.12+) for a short time slice (``sched_setattr``'s
  ``sched_runtime`` for a normal task): its virtual deadline is then earlier than a CPU-bound
  task's, so on waking it preempts that task instead of waiting for the end of its slice. Older
  kernels ignore the request.

Raising priority (negative niceness, real-time policies) needs privileges a service should not
ask for, and is not offered here.
"""

from __future__ import annotations

import ctypes
import logging
import os
import platform

log = logging.getLogger("surrogate.cpu")

_SCHED_SETATTR = {"x86_64": 314, "aarch64": 274}
_SCHED_OTHER = 0
_REAL_TIME = {getattr(os, "SCHED_FIFO", 1), getattr(os, "SCHED_RR", 2)}
_MIN_SLICE_S = 0.0001  # the kernel clamps a requested slice to [0.1 ms, 100 ms]
_MAX_SLICE_S = 0.1


class _SchedAttr(ctypes.Structure):
    _fields_ = [
        ("size", ctypes.c_uint32),
        ("sched_policy", ctypes.c_uint32),
        ("sched_flags", ctypes.c_uint64),
        ("sched_nice", ctypes.c_int32),
        ("sched_priority", ctypes.c_uint32),
        ("sched_runtime", ctypes.c_uint64),
        ("sched_deadline", ctypes.c_uint64),
        ("sched_period", ctypes.c_uint64),
    ]


def thread_ids() -> list[int]:
    """The kernel ids of this process's threads (just this one's where /proc is missing)."""
    try:
        return sorted(int(t) for t in os.listdir("/proc/self/task"))
    except OSError:
        return [0]


def lower_priority(niceness: int, idle: bool = False) -> None:
    """Lower every thread of this process to ``niceness`` (0..19), and to ``SCHED_IDLE`` if
    ``idle``. A thread that has already ended is skipped, and so is one a library put under a
    real-time policy (Zenoh's shared-memory watchdogs, where it may)."""
    if not 0 <= niceness <= 19:
        raise ValueError(f"niceness must be in 0..19 (lowering only), got {niceness}")
    for tid in thread_ids():
        try:
            if os.sched_getscheduler(tid) in _REAL_TIME:
                continue
            if idle and hasattr(os, "SCHED_IDLE"):
                os.sched_setscheduler(tid, os.SCHED_IDLE, os.sched_param(0))
            if os.getpriority(os.PRIO_PROCESS, tid) < niceness:
                os.setpriority(os.PRIO_PROCESS, tid, niceness)
        except ProcessLookupError:
            continue


def request_short_slice(slice_s: float) -> bool:
    """Ask for a ``slice_s`` time slice for every thread of this process (kept at its policy
    ``SCHED_OTHER`` and its niceness); returns whether the kernel accepted the call."""
    if not _MIN_SLICE_S <= slice_s <= _MAX_SLICE_S:
        raise ValueError(f"slice must be in [{_MIN_SLICE_S}, {_MAX_SLICE_S}] s, got {slice_s}")
    number = _SCHED_SETATTR.get(platform.machine())
    if number is None or not hasattr(os, "sched_getscheduler"):
        log.info("no sched_setattr on %s: keeping the default time slice", platform.machine())
        return False
    libc = ctypes.CDLL(None, use_errno=True)
    ok = True
    for tid in thread_ids():
        try:
            if os.sched_getscheduler(tid) != _SCHED_OTHER:
                continue  # an idle or batch thread keeps its policy and its slice
            nice = os.getpriority(os.PRIO_PROCESS, tid)
        except ProcessLookupError:
            continue
        attr = _SchedAttr(
            size=ctypes.sizeof(_SchedAttr),
            sched_policy=_SCHED_OTHER,
            sched_nice=nice,
            sched_runtime=round(slice_s * 1e9),
        )
        if libc.syscall(number, tid, ctypes.byref(attr), 0) != 0:
            err = ctypes.get_errno()
            if err != 3:  # ESRCH: the thread ended meanwhile
                log.warning("sched_setattr(slice %.2f ms) refused: %s", slice_s * 1e3, os.strerror(err))
                ok = False
    return ok


def current_slice_ns(tid: int = 0) -> int | None:
    """The slice the kernel reports for a thread (``/proc/<pid>/task/<tid>/sched``'s ``se.slice``),
    None where it is not reported."""
    path = f"/proc/self/task/{tid}/sched" if tid else "/proc/thread-self/sched"
    try:
        with open(path) as f:
            for line in f:
                if line.startswith("se.slice"):
                    return int(float(line.split(":")[1]))
    except OSError:
        return None
    return None
