"""``python -m services.supervisor.orphan_guard SUPERVISOR_PID -- ARGV...``: ask Linux to send
SIGTERM to this process when the supervisor dies, start the escalator, then ``exec`` ARGV (same
pid, same process).

The escalator is a small forked process in the service's process group. It blocks on the
supervisor's pipe (``$SURROGATE_SUPERVISOR_FD``, see :mod:`services.supervisor.orphan`); at EOF
(the supervisor is gone) it sends SIGTERM to the group and, :data:`KILL_AFTER_S` later, SIGKILL.
A service that hangs while stopping (seen: a Zenoh client closing as its router dies) is
therefore gone within 2 s all the same. The escalator dies with the service (its own
parent-death signal is SIGKILL) and ignores SIGTERM, so it outlives neither the service nor a
group SIGTERM's effect.

Why a wrapper and not ``preexec_fn``: ``preexec_fn`` runs Python between ``fork`` and ``exec``
in a child of a multi-threaded supervisor (output pumps, Zenoh), which CPython documents as
unsafe (a lock held by another thread at fork time can deadlock the child). Here the
``prctl(PR_SET_PDEATHSIG)`` call runs in a fresh single-threaded interpreter, and the setting
survives ``execve`` (Linux clears it only for set-user-ID or set-group-ID programs).

Two caveats, and how they are handled:

- PDEATHSIG fires when the *thread* that forked the child ends, not the process. Every service
  is started by the thread that runs :meth:`Supervisor.run`, which outlives its children (the
  supervisor checks it, see ``Supervisor._start``).
- A supervisor that died between ``fork`` and the ``prctl`` call would never signal us: after
  the call, a parent pid other than SUPERVISOR_PID means it is gone already, and we exit.

On other systems the wrapper only ``exec``\\ s; the pipe of :mod:`services.supervisor.orphan`
covers them. Imports nothing but the standard library, so it adds ~20 ms to a service's start.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import time

PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
DEATH_SIGNAL = signal.SIGTERM
"""SIGTERM, not SIGKILL: services stop as on Ctrl-C (the recorder closes its file)."""
KILL_AFTER_S = 1.5
"""From the supervisor's death to SIGKILL of a service that has not stopped on SIGTERM [s]."""
EXIT_PARENT_GONE = 75  # EX_TEMPFAIL
SUPERVISOR_FD_ENV = "SURROGATE_SUPERVISOR_FD"  # as services.supervisor.orphan (not imported: stdlib only here)


def guard_command(supervisor_pid: int, argv: list[str]) -> list[str]:
    """The command that runs ``argv`` under this guard."""
    return [sys.executable, "-m", "services.supervisor.orphan_guard", str(supervisor_pid), "--", *argv]


def set_parent_death_signal(signum: int = DEATH_SIGNAL) -> bool:
    """``prctl(PR_SET_PDEATHSIG, signum)``; ``False`` where it does not exist (not Linux)."""
    if not sys.platform.startswith("linux"):
        return False
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(PR_SET_PDEATHSIG, int(signum), 0, 0, 0) != 0:
        raise OSError(ctypes.get_errno(), "prctl(PR_SET_PDEATHSIG) failed")
    return True


def start_escalator(lifeline_fd: int, kill_after_s: float = KILL_AFTER_S) -> int:
    """Fork the escalator (see the module's docstring); returns its pid (in the caller)."""
    guard_pid = os.getpid()
    pid = os.fork()
    if pid:
        return pid
    try:  # the escalator: never returns
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        if set_parent_death_signal(signal.SIGKILL) and os.getppid() != guard_pid:
            os._exit(0)  # the service is gone already
        devnull = os.open(os.devnull, os.O_RDWR)
        for fd in (0, 1, 2):  # let go of the service's output pipe, or the supervisor waits for us
            os.dup2(devnull, fd)
        while os.read(lifeline_fd, 1):
            pass
        group = os.getpgid(0)
        os.killpg(group, signal.SIGTERM)
        time.sleep(kill_after_s)
        os.killpg(group, signal.SIGKILL)
    finally:
        os._exit(0)


def main(argv: list[str]) -> int:
    if len(argv) < 3 or argv[1] != "--" or not argv[0].isdigit():
        print("usage: python -m services.supervisor.orphan_guard SUPERVISOR_PID -- COMMAND [ARGS...]", file=sys.stderr)
        return 2
    supervisor_pid, command = int(argv[0]), argv[2:]
    if set_parent_death_signal() and os.getppid() != supervisor_pid:
        print(f"orphan_guard: supervisor {supervisor_pid} is gone; not starting {command[0]}", file=sys.stderr)
        return EXIT_PARENT_GONE
    lifeline = os.environ.get(SUPERVISOR_FD_ENV, "")
    if lifeline.isdigit():
        start_escalator(int(lifeline))
    try:
        os.execvp(command[0], command)
    except OSError as exc:
        print(f"orphan_guard: cannot run {command[0]}: {exc}", file=sys.stderr)
        return 127
    return 0  # not reached: exec replaced this process


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
