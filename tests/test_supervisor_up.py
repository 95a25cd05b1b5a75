"""``surrogate up`` with real processes: a real router, real services, kill -9, ordered stop."""

from __future__ import annotations

import contextlib
import os
import re
import signal
import subprocess
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import yaml
from conftest import REPO, free_port, surrogate_command

from services.bus import open_bus
from services.config import BusConfig

pytestmark = pytest.mark.slow


class Up:
    """A running ``surrogate up`` with its output collected line by line."""

    def __init__(self, stack: Path, *args: str, env: dict[str, str] | None = None) -> None:
        self.lines: list[str] = []
        self._cond = threading.Condition()
        self.proc = subprocess.Popen(
            surrogate_command("up", str(stack), "--colour", "never", *args),
            cwd=REPO,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            env={**os.environ, **(env or {}), "SURROGATE_LOG": "INFO"},
        )
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            with self._cond:
                self.lines.append(line.rstrip("\n"))
                self._cond.notify_all()

    def wait_line(self, pattern: str, timeout: float = 30.0, after: int = 0) -> re.Match[str]:
        regex = re.compile(pattern)
        deadline = time.monotonic() + timeout
        with self._cond:
            while True:
                for line in self.lines[after:]:
                    match = regex.search(line)
                    if match:
                        return match
                remaining = deadline - time.monotonic()
                if remaining <= 0 or (self.proc.poll() is not None and not self._reader.is_alive()):
                    raise AssertionError(f"no line matching {pattern!r}; output:\n" + "\n".join(self.lines))
                self._cond.wait(min(remaining, 0.1))

    def stop(self, timeout: float = 30.0) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        code = self.proc.wait(timeout)
        self._reader.join(5)
        return code

    def output(self) -> str:
        return "\n".join(self.lines)

    def kill_all(self) -> None:
        """After a failed test: kill the supervisor and every service it started (each leads its
        own process group, so they would outlive a killed supervisor)."""
        if self.proc.poll() is not None:
            return  # it exited by itself, after stopping its services
        self.proc.kill()
        self.proc.wait()
        for match in re.finditer(r"started \S+ \(pid (\d+)\)", self.output()):
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(int(match.group(1)), signal.SIGKILL)


def write_stack(path: Path, services: dict[str, object]) -> Path:
    path.write_text(yaml.safe_dump({"name": path.stem, "services": services}))
    return path


ROUTER = {
    "command": ["surrogate", "router", "--listen", "${SURROGATE_ROUTER}"],
    "ready": {"wait": "tcp", "endpoint": "${SURROGATE_ROUTER}"},
    "restart": {"policy": "always"},
}


@pytest.fixture()
def endpoint() -> str:
    return f"tcp/127.0.0.1:{free_port()}"


@pytest.fixture()
def up_factory() -> Iterator[list[Up]]:
    started: list[Up] = []
    yield started
    for up in started:
        up.kill_all()


def test_kill_9_service_is_restarted_and_its_token_returns_within_2_s(
    tmp_path: Path, endpoint: str, up_factory: list[Up]
) -> None:
    stack = write_stack(
        tmp_path / "probe.yaml",
        {
            "router": ROUTER,
            "probe": {
                "command": ["surrogate", "probe"],
                "depends_on": ["router"],
                "restart": {"policy": "always", "backoff_initial_s": 0.1},
            },
        },
    )
    up = Up(stack, "--connect", endpoint)
    up_factory.append(up)
    up.wait_line(r"all 2 services ready")
    pid = int(up.wait_line(r"started probe \(pid (\d+)\)").group(1))

    events: list[tuple[str, bool, float]] = []
    seen = threading.Condition()

    def on_token(service: str, alive: bool) -> None:
        with seen:
            events.append((service, alive, time.monotonic()))
            seen.notify_all()

    with open_bus(BusConfig(connect=(endpoint,))) as bus:
        bus.watch_liveliness(on_token)
        with seen:
            assert seen.wait_for(lambda: ("probe", True) in [(s, a) for s, a, _ in events], 5.0)
        mark = len(events)
        killed_at = time.monotonic()
        os.kill(pid, signal.SIGKILL)
        with seen:
            assert seen.wait_for(
                lambda: [(s, a) for s, a, _ in events[mark:] if s == "probe"] == [("probe", False), ("probe", True)],
                10.0,
            ), events
        gone_at = next(t for s, a, t in events[mark:] if s == "probe" and not a)
        back_at = next(t for s, a, t in events[mark:] if s == "probe" and a)

    gone_to_back = back_at - gone_at
    kill_to_back = back_at - killed_at
    print(
        f"kill -9 → token gone {gone_at - killed_at:.3f} s, gone → back {gone_to_back:.3f} s, kill → back {kill_to_back:.3f} s"
    )
    assert gone_to_back <= 2.0
    assert kill_to_back <= 2.0
    up.wait_line(r"probe killed by SIGKILL after .*restart 1 in 0\.10 s")
    new_pid = int(
        up.wait_line(
            r"started probe \(pid (\d+)\)",
            after=up.lines.index(next(line for line in up.lines if "killed by SIGKILL" in line)),
        ).group(1)
    )
    assert new_pid != pid
    up.wait_line(r"liveliness token probe is gone")
    up.wait_line(r"liveliness token probe is back after \d+\.\d+ s")

    assert up.stop() == 0
    out = up.output()
    assert out.index("stopped probe") < out.index("stopped router")


def test_restart_policies_with_the_rest_still_running(tmp_path: Path, endpoint: str, up_factory: list[Up]) -> None:
    crash = ["python", "-c", "import sys, time; print('crashing', flush=True); time.sleep(0.2); sys.exit(3)"]
    clean = ["python", "-c", "print('done', flush=True)"]
    stack = write_stack(
        tmp_path / "policies.yaml",
        {
            "router": ROUTER,
            "steady": {"command": ["surrogate", "probe"], "depends_on": ["router"], "ready": {"token": "probe"}},
            "crasher": {
                "command": crash,
                "ready": {"wait": "none"},
                "restart": {"policy": "on-failure", "backoff_initial_s": 0.05, "backoff_max_s": 0.1, "max_restarts": 2},
            },
            "oneshot": {"command": clean, "ready": {"wait": "none"}, "restart": {"policy": "on-failure"}},
            "never": {"command": crash, "ready": {"wait": "none"}, "restart": {"policy": "never"}},
        },
    )
    up = Up(stack, "--connect", endpoint, "--duration", "3")
    up_factory.append(up)
    code = up.proc.wait(60)
    up._reader.join(5)
    out = up.output()
    assert code == 1, out  # a service gave up
    assert len(re.findall(r"\[crasher\s*\] crashing", out)) == 3, out  # first run + max_restarts 2
    assert "crasher exit code 3 after" in out and "gave up after 2 consecutive restarts" in out
    assert "oneshot exit code 0" in out and "not restarting: exited cleanly" in out
    assert len(re.findall(r"\[never\s*\] crashing", out)) == 1 and "restart policy is 'never'" in out
    assert "liveliness token probe is gone" not in out  # the steady service was never disturbed
    assert "stopped steady (exit code 0)" in out


def test_start_up_failure_names_the_service_and_its_last_lines(router: BusConfig, tmp_path: Path) -> None:
    stack = write_stack(
        tmp_path / "broken.yaml",
        {
            "bad": {
                "command": ["python", "-c", "import sys; print('cannot open the model file', flush=True); sys.exit(3)"]
            }
        },
    )
    result = subprocess.run(
        surrogate_command("up", str(stack), "--colour", "never", "--connect", router.connect[0]),
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 1
    assert "service 'bad' exited while starting (exit code 3)" in result.stdout
    assert "cannot open the model file" in result.stdout.split("its last output lines:")[1]


def test_readiness_timeout_names_the_token(router: BusConfig, tmp_path: Path) -> None:
    stack = write_stack(
        tmp_path / "slow.yaml",
        {
            "sleepy": {
                "command": ["python", "-c", "import time; print('warming up', flush=True); time.sleep(30)"],
                "ready": {"timeout_s": 1.0},
                "stop_timeout_s": 0.5,
            }
        },
    )
    started = time.monotonic()
    result = subprocess.run(
        surrogate_command("up", str(stack), "--colour", "never", "--connect", router.connect[0], "--namespace", "ns_t"),
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 1
    assert "did not declare its liveliness token ns_t/health/sleepy within 1 s" in result.stdout
    assert "warming up" in result.stdout
    assert time.monotonic() - started < 15


def test_sigterm_stops_in_reverse_order_and_escalates_to_sigkill(
    tmp_path: Path, endpoint: str, up_factory: list[Up]
) -> None:
    stubborn = [
        "python",
        "-c",
        "import signal, time; signal.signal(signal.SIGTERM, signal.SIG_IGN); print('up', flush=True); time.sleep(60)",
    ]
    stack = write_stack(
        tmp_path / "order.yaml",
        {
            "router": ROUTER,
            "recorder_like": {
                "command": ["surrogate", "probe"],
                "depends_on": ["router"],
                "ready": {"token": "probe"},
                "stop_last": True,
            },
            "stubborn": {
                "command": stubborn,
                "depends_on": ["router"],
                "ready": {"wait": "none"},
                "stop_timeout_s": 0.5,
            },
        },
    )
    up = Up(stack, "--connect", endpoint)
    up_factory.append(up)
    up.wait_line(r"all 3 services ready")
    up.wait_line(r"\[stubborn\s*\] up")
    assert up.stop() == 0
    out = up.output()
    assert "stopped stubborn (killed by SIGKILL; SIGKILL after 0.5 s)" in out
    assert out.index("stopped stubborn") < out.index("stopped recorder_like") < out.index("stopped router")


def test_namespace_and_connect_reach_every_service(router: BusConfig, tmp_path: Path) -> None:
    """A stack without its own router (``--except router`` style) on another namespace."""
    stack = write_stack(tmp_path / "ns.yaml", {"probe": {"command": ["surrogate", "probe"]}})
    seen: list[str] = []
    with open_bus(BusConfig(connect=router.connect, namespace="robot_b")) as bus:
        bus.watch_liveliness(lambda service, alive: seen.append(service) if alive else None)
        result = subprocess.run(
            surrogate_command(
                "up",
                str(stack),
                "--colour",
                "never",
                "--connect",
                router.connect[0],
                "--namespace",
                "robot_b",
                "--duration",
                "1",
            ),
            cwd=REPO,
            capture_output=True,
            text=True,
            timeout=60,
            env={**os.environ, "SURROGATE_LOG": "INFO"},
        )
    assert result.returncode == 0, result.stdout
    assert "probe ready" in result.stdout
    assert f"connect ['{router.connect[0]}'], namespace 'robot_b'" in result.stdout
    assert "probe" in seen


def test_kill_9_router_is_restarted_and_clients_reconnect(tmp_path: Path, endpoint: str, up_factory: list[Up]) -> None:
    stack = write_stack(
        tmp_path / "router.yaml",
        {"router": ROUTER, "probe": {"command": ["surrogate", "probe"], "depends_on": ["router"]}},
    )
    up = Up(stack, "--connect", endpoint)
    up_factory.append(up)
    up.wait_line(r"all 2 services ready")
    pid = int(up.wait_line(r"started router \(pid (\d+)\)").group(1))
    mark = len(up.lines)
    os.kill(pid, signal.SIGKILL)
    up.wait_line(r"router killed by SIGKILL", after=mark)
    back = up.wait_line(r"liveliness token probe is back after (\d+\.\d+) s", after=mark, timeout=15)
    print(f"kill -9 router: probe's token back after {back.group(1)} s")  # ~1-3 s on a quiet machine
    assert float(back.group(1)) <= 12.0  # loose: a loaded machine delays the restart and the reconnect
    assert "probe killed" not in up.output() and "probe exit" not in up.output()  # the client survived
    assert up.stop() == 0
