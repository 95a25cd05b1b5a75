"""Run the robot stack and the operator stack, each in its own network namespace, from a
generated deployment (``services.acl.deployment``): what the two-host test and benchmark share.

Each host's ``surrogate up`` runs under ``ip netns exec`` (which ``exec``s, so the process is the
supervisor itself and SIGTERM stops its stack in order). Output lines go to a log file per host
and are watched for the supervisor's ``all N services ready`` line.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from services.hosts.netns import TwoHosts

REPO = Path(__file__).resolve().parents[2]


@dataclass
class HostProcess:
    """One process on one host, its output kept in ``log`` and in ``lines``."""

    name: str
    proc: subprocess.Popen[str]
    log: Path
    lines: list[str] = field(default_factory=list)
    _reader: threading.Thread | None = None

    def start_reading(self) -> HostProcess:
        def read() -> None:
            assert self.proc.stdout is not None
            with self.log.open("w") as out:
                for line in self.proc.stdout:
                    self.lines.append(line.rstrip("\n"))
                    out.write(line)
                    out.flush()

        self._reader = threading.Thread(target=read, name=f"output of {self.name}", daemon=True)
        self._reader.start()
        return self

    def wait_for_line(self, text: str, timeout_s: float) -> str:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for line in list(self.lines):
                if text in line:
                    return line
            if self.proc.poll() is not None:
                break
            time.sleep(0.1)
        tail = "\n".join(self.lines[-25:])
        raise RuntimeError(f"{self.name}: no line with {text!r} within {timeout_s:g} s; last output:\n{tail}")

    def stop(self, timeout_s: float = 30.0) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self._reader is not None:
            self._reader.join(timeout=5)
        return int(self.proc.returncode)


def host_env(deploy: Path, host: str, extra: dict[str, str] | None = None) -> dict[str, str]:
    """Environment of a host's ``surrogate up``: its router config, its services' credentials,
    the supervisor's own credentials."""
    folder = deploy / host
    return {
        **os.environ,
        "PYTHONPATH": str(REPO),
        "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"),
        "NO_COLOR": "1",
        "SURROGATE_ROUTER_CONFIG": str(folder / "router.json5"),
        "SURROGATE_CREDENTIALS": str(folder / "clients"),
        "SURROGATE_ZENOH_CONFIG": str(folder / "clients" / "supervisor.json5"),
        **(extra or {}),
    }


def start_on(
    hosts: TwoHosts,
    namespace: str,
    name: str,
    argv: list[str],
    env: dict[str, str],
    logs: Path,
    module: str = "services.cli",
) -> HostProcess:
    """``python -m MODULE ARGV`` (by default ``surrogate ARGV``) inside ``namespace``."""
    proc = subprocess.Popen(
        [*hosts.exec_prefix(namespace), sys.executable, "-m", module, *argv],
        cwd=REPO,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    return HostProcess(name, proc, logs / f"{name}.log").start_reading()
