"""CPU scheduling hints: every thread of the process gets them, none needs a privilege, bad values
are refused. Each check runs in a child process: a lowered priority cannot be raised back."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

from services.cpu_priority import lower_priority, request_short_slice

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="per-thread scheduling is Linux's")


def run_child(code: str) -> str:
    env = {**os.environ, "PYTHONPATH": os.getcwd()}
    out = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, env=env, timeout=60
    )
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


def test_lower_priority_reaches_threads_started_before_it() -> None:
    out = run_child(
        """
        import os, threading
        from services.cpu_priority import lower_priority, thread_ids
        gate = threading.Event()
        worker = threading.Thread(target=gate.wait)
        worker.start()
        lower_priority(7, idle=True)
        tids = thread_ids()
        print(len(tids), {os.getpriority(os.PRIO_PROCESS, t) for t in tids},
              {os.sched_getscheduler(t) == os.SCHED_IDLE for t in tids})
        gate.set()
        """
    )
    assert out == "2 {7} {True}"


def test_lower_priority_never_raises_a_niceness() -> None:
    out = run_child(
        """
        import os
        from services.cpu_priority import lower_priority
        os.nice(9)
        lower_priority(5)
        print(os.getpriority(os.PRIO_PROCESS, 0))
        """
    )
    assert out == "9"


def test_short_slice_is_granted_to_every_thread() -> None:
    out = run_child(
        """
        import threading
        from services.cpu_priority import current_slice_ns, request_short_slice, thread_ids
        gate = threading.Event()
        worker = threading.Thread(target=gate.wait)
        worker.start()
        before = current_slice_ns()
        ok = request_short_slice(0.0005)
        print(before, ok, sorted({current_slice_ns(t) for t in thread_ids()}))
        gate.set()
        """
    )
    before, ok, after = out.split(" ", 2)
    if before == "None":
        pytest.skip("this kernel does not report se.slice (/proc/<pid>/sched)")
    assert ok == "True" and after == "[500000]"


@pytest.mark.parametrize("niceness", [-1, 20])
def test_priority_out_of_range_is_refused(niceness: int) -> None:
    with pytest.raises(ValueError, match=r"niceness must be in 0\.\.19"):
        lower_priority(niceness)


@pytest.mark.parametrize("slice_s", [0.0, 0.00005, 0.5])
def test_slice_out_of_range_is_refused(slice_s: float) -> None:
    with pytest.raises(ValueError, match="slice must be in"):
        request_short_slice(slice_s)
