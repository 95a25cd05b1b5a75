"""No orphans: a ``surrogate up`` killed with SIGKILL leaves no service running after 2 s; a
service's watchdog stops it when its supervisor's pipe reads EOF or its router is gone for good."""

from __future__ import annotations

import contextlib
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from conftest import REPO, free_port
from test_supervisor_up import Up

from services.supervisor.orphan import RouterAbsence, tcp_probe, watch_orphaning
from services.supervisor.orphan_guard import EXIT_PARENT_GONE, guard_command
from services.supervisor.process import process_group_members

STACK = REPO / "tests" / "stacks" / "no_orphans.yaml"
linux_only = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux only")


def alive(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie has exited: it only waits for a parent to reap it)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


@linux_only
@pytest.mark.slow
def test_kill_9_of_surrogate_up_leaves_no_service_running_after_2_s(tmp_path: Path) -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    up = Up(STACK, "--connect", endpoint, env={"SURROGATE_RECORDINGS": str(tmp_path)})
    pids: dict[str, int] = {}
    try:
        up.wait_line(r"all 5 services ready", timeout=90)
        up.wait_line(r"\[stubborn\s*\] up")
        pids = {m.group(1): int(m.group(2)) for m in re.finditer(r"started (\S+) \(pid (\d+)\)", up.output())}
        assert set(pids) == {"router", "recorder", "probe", "clock", "stubborn"}, up.output()
        assert all(alive(pid) for pid in pids.values())
        groups = set(pids.values())  # each service leads its own process group
        assert len(process_group_members(groups)) == 2 * len(groups), "a service and its escalator per group"
        up.proc.kill()
        killed_at = time.monotonic()
        up.proc.wait(10)
        left = dict(pids)
        while left and time.monotonic() - killed_at < 2.0:
            left = {name: pid for name, pid in left.items() if alive(pid)}
            time.sleep(0.02)
        print(f"last service gone {time.monotonic() - killed_at:.2f} s after kill -9 of surrogate up")
        assert not left, f"still running 2 s after kill -9 of surrogate up: {left}"
        assert not process_group_members(groups), "a process of a service's group outlived it"
    finally:
        for pid in pids.values():
            with contextlib.suppress(ProcessLookupError):
                os.killpg(pid, signal.SIGKILL)
    # SIGTERM, not SIGKILL: the recorder closed its file (summary written), as on Ctrl-C
    recorded = list(tmp_path.glob("*.mcap"))
    assert len(recorded) == 1
    assert recorded[0].read_bytes().endswith(b"\x89MCAP0\r\n"), "the recording was not closed"


@linux_only
def test_the_guard_refuses_to_start_a_service_whose_supervisor_is_already_gone() -> None:
    not_my_parent = 1  # init: the guard's real parent is this test process
    result = subprocess.run(
        guard_command(not_my_parent, [sys.executable, "-c", "print('started')"]),
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert result.returncode == EXIT_PARENT_GONE
    assert "supervisor 1 is gone; not starting" in result.stderr and "started" not in result.stdout
    ok = subprocess.run(
        guard_command(os.getpid(), [sys.executable, "-c", "import os; print(os.getpid())"]),
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert ok.returncode == 0 and ok.stdout.strip().isdigit(), ok.stderr


@linux_only
def test_the_guard_signals_a_service_when_its_parent_dies(tmp_path: Path) -> None:
    """A parent process starts a guarded sleeper and is killed: the sleeper gets SIGTERM."""
    pid_file = tmp_path / "child.pid"
    parent = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import os, subprocess, sys, time\n"
            "from services.supervisor.orphan_guard import guard_command\n"
            f"child = subprocess.Popen(guard_command(os.getpid(), [sys.executable, '-c', 'import time; time.sleep(60)']))\n"
            f"open({str(pid_file)!r}, 'w').write(str(child.pid))\n"
            "time.sleep(60)\n",
        ],
        cwd=REPO,
        env={**os.environ, "PYTHONPATH": str(REPO)},
    )
    deadline = time.monotonic() + 20
    while not (pid_file.exists() and pid_file.read_text()) and time.monotonic() < deadline:
        time.sleep(0.02)
    child = int(pid_file.read_text())
    time.sleep(0.3)  # the guard has exec'd the sleeper
    assert alive(child)
    parent.kill()
    parent.wait()
    deadline = time.monotonic() + 5
    while alive(child) and time.monotonic() < deadline:
        time.sleep(0.02)
    if alive(child):
        os.kill(child, signal.SIGKILL)
        pytest.fail("the guarded child outlived its parent")


def test_router_absence_needs_the_whole_grace_period_without_a_break() -> None:
    absence = RouterAbsence(grace_s=10.0)
    assert not absence.update(False, 0.0)
    assert not absence.update(False, 9.9)
    assert not absence.update(True, 10.0)  # back: the count starts again
    assert not absence.update(False, 11.0)
    assert not absence.update(False, 20.9)
    assert absence.update(False, 21.0)
    with pytest.raises(ValueError, match="grace_s must be > 0 s, got 0"):
        RouterAbsence(0.0)


def test_watchdog_fires_once_when_the_supervisor_pipe_reads_eof() -> None:
    read_end, write_end = os.pipe()
    fired: list[float] = []
    done = threading.Event()

    def on_orphaned() -> None:
        fired.append(time.monotonic())
        done.set()

    stop_watching = watch_orphaning(on_orphaned, supervisor_fd=read_end)
    assert not done.wait(0.2)  # the supervisor is alive: nothing happens
    os.close(write_end)  # what the kernel does when the supervisor dies
    assert done.wait(5.0)
    stop_watching()
    os.close(read_end)
    assert len(fired) == 1


def test_watchdog_stops_a_service_whose_router_is_gone_for_good() -> None:
    reachable = [True]
    done = threading.Event()
    probes: list[bool] = []

    def probe() -> bool:
        probes.append(reachable[0])
        return reachable[0]

    watch_orphaning(done.set, probe=probe, grace_s=0.2, period_s=0.02)
    assert not done.wait(0.3)  # reachable: no stop however long
    reachable[0] = False
    assert done.wait(5.0)
    unreachable = probes[probes.index(False) :]
    assert len(unreachable) >= 0.2 / 0.02 - 1, "it stopped before the grace period"


def test_tcp_probe_sees_a_listening_router_and_refuses_nothing_it_cannot_probe() -> None:
    import socket

    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen()
        port = server.getsockname()[1]
        assert tcp_probe([f"tcp/127.0.0.1:{port}"])()
        assert tcp_probe([f"tls/127.0.0.1:{free_port()}", f"tcp/127.0.0.1:{port}"])()
    assert not tcp_probe([f"tcp/127.0.0.1:{free_port()}"])()
    assert tcp_probe(["unixsock-stream//tmp/router.sock"])()  # cannot probe: never says gone


def test_the_recorder_closes_its_file_and_exits_when_the_supervisor_pipe_reads_eof(
    tmp_path: Path, bus_env: dict[str, str]
) -> None:
    """The portable path, without the guard: only the lifeline pipe tells the recorder."""
    read_end, write_end = os.pipe()
    out = tmp_path / "run.mcap"
    recorder = subprocess.Popen(
        [sys.executable, "-m", "services.cli", "record", "--out", str(out)],
        cwd=REPO,
        env={**bus_env, "SURROGATE_SUPERVISOR_FD": str(read_end), "SURROGATE_LOG": "INFO"},
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        pass_fds=(read_end,),
    )
    os.close(read_end)
    try:
        deadline = time.monotonic() + 20
        while not out.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.5)
        assert recorder.poll() is None, "the recorder stopped before its supervisor went"
        os.close(write_end)  # the supervisor is gone
        output, _ = recorder.communicate(timeout=10)
    finally:
        if recorder.poll() is None:
            recorder.kill()
            recorder.wait()
    assert recorder.returncode == 0, output
    assert "the supervisor that started this service is gone" in output
    assert out.read_bytes().endswith(b"\x89MCAP0\r\n"), "the recording was not closed"
