"""One running service: its OS process, its output pumped line by line, a graceful stop."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from services.supervisor.orphan import SUPERVISOR_FD_ENV
from services.supervisor.orphan_guard import guard_command

TAIL_LINES = 20


def resolve_command(argv: Sequence[str]) -> list[str]:
    """``surrogate ...`` and ``python ...`` run with this interpreter, so a stack works from a
    virtual environment that is not activated."""
    if argv[0] == "surrogate":
        return [sys.executable, "-m", "services.cli", *argv[1:]]
    if argv[0] in ("python", "python3"):
        return [sys.executable, *argv[1:]]
    return list(argv)


class ServiceProcess:
    """A child process in its own process group (a terminal's Ctrl-C reaches only the supervisor,
    which stops services in order), with its merged stdout/stderr sent to ``on_line``.

    ``lifeline_fd`` is the read end of a pipe whose write end only the supervisor holds: the
    child inherits it (its number in ``$SURROGATE_SUPERVISOR_FD``) and reads EOF once the
    supervisor is gone, however it died. The child runs under
    :mod:`~services.supervisor.orphan_guard` (on Linux SIGTERM when the supervisor dies; then
    SIGKILL 1.5 s after the pipe's EOF), so a ``kill -9`` of the supervisor leaves no service running.
    """

    def __init__(
        self,
        name: str,
        argv: Sequence[str],
        env: Mapping[str, str],
        on_line: Callable[[str, str], None],
        cwd: str | None = None,
        lifeline_fd: int | None = None,
    ) -> None:
        self.name = name
        self.lifeline_fd = lifeline_fd
        self.cwd = cwd
        self.argv = list(argv)
        self._env = dict(env)
        self._on_line = on_line
        self.tail: deque[str] = deque(maxlen=TAIL_LINES)
        """The last output lines (for error messages)."""
        self.popen: subprocess.Popen[bytes] | None = None
        self.started_at = 0.0
        self._pump: threading.Thread | None = None

    @property
    def pid(self) -> int | None:
        return self.popen.pid if self.popen is not None else None

    def start(self) -> None:
        """Start the process. Call it from a thread that outlives the child: Linux sends the
        parent-death signal when the *thread* that forked the child ends."""
        self.tail.clear()
        argv = guard_command(os.getpid(), self.argv)
        env = dict(self._env)
        fds: tuple[int, ...] = ()
        if self.lifeline_fd is not None:
            env[SUPERVISOR_FD_ENV] = str(self.lifeline_fd)
            fds = (self.lifeline_fd,)
        self.popen = subprocess.Popen(
            argv,
            env=env,
            cwd=self.cwd,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            start_new_session=True,
            pass_fds=fds,
        )
        self.started_at = time.monotonic()
        self._pump = threading.Thread(
            target=self._read_output, args=(self.popen,), name=f"{self.name}-output", daemon=True
        )
        self._pump.start()

    def _read_output(self, popen: subprocess.Popen[bytes]) -> None:
        assert popen.stdout is not None
        for raw in popen.stdout:
            text = raw.decode("utf-8", errors="replace").rstrip("\r\n")
            self.tail.append(text)
            self._on_line(self.name, text)
        popen.stdout.close()

    def poll(self) -> int | None:
        """The exit code if it has exited (negative: the signal that killed it), else ``None``."""
        return self.popen.poll() if self.popen is not None else None

    def running(self) -> bool:
        return self.popen is not None and self.popen.poll() is None

    def ran_for_s(self) -> float:
        return time.monotonic() - self.started_at

    def signal(self, signum: int) -> None:
        """Send ``signum`` to the service's whole process group (it may have children)."""
        if self.popen is None or self.popen.poll() is not None:
            return
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.popen.pid, signum)

    def stop(self, timeout_s: float, force: threading.Event | None = None) -> tuple[int | None, bool]:
        """SIGTERM, wait up to ``timeout_s`` (or until ``force`` is set), then SIGKILL.

        Returns ``(exit code, killed)``; ``killed`` says SIGKILL was needed.
        """
        if self.popen is None:
            return None, False
        self.signal(signal.SIGTERM)
        deadline = time.monotonic() + timeout_s
        while self.popen.poll() is None and time.monotonic() < deadline:
            if force is not None and force.is_set():
                break
            time.sleep(0.02)
        killed = False
        if self.popen.poll() is None:
            self.signal(signal.SIGKILL)
            killed = True
        code = self.popen.wait()
        self.join_output(1.0)
        return code, killed

    def join_output(self, timeout_s: float) -> None:
        if self._pump is not None:
            self._pump.join(timeout_s)

    def last_lines(self, n: int = 10) -> list[str]:
        return list(self.tail)[-n:]


def process_group_members(groups: set[int]) -> set[int]:
    """Live (not zombie) processes whose process group is one of ``groups``: a service and
    whatever it started (Linux ``/proc``; what the no-orphans check and benchmark count)."""
    found = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except (FileNotFoundError, ProcessLookupError):
                continue
            if fields[0] != "Z" and int(fields[2]) in groups:
                found.add(int(entry.name))
    return found
