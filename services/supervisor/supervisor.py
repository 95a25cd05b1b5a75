"""The process manager: start a stack in dependency order, wait for readiness, restart crashed
services with backoff while the rest keep running, stop everything in reverse order.

Why not supervisord, honcho or circus: none of them waits for a Zenoh liveliness token before
starting the next service, none orders start-up by a dependency graph (supervisord has only
numeric priorities, honcho starts everything at once, circus has no dependencies), and none stops
in reverse dependency order with one service (the recorder) held back until the end. What is
needed is small: this module, on top of :mod:`subprocess` and the bus's liveliness API.
"""

from __future__ import annotations

import os
import shlex
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from schemas.registry import health_key
from services.bus_api import Bus, BusError
from services.config import BusConfig
from services.supervisor.logs import PrefixedOutput
from services.supervisor.process import ServiceProcess, resolve_command
from services.supervisor.readiness import LivelinessBoard, tcp_accepts
from services.supervisor.restarts import RestartTracker, describe_exit
from services.supervisor.stack import ServiceSpec, Stack, StackError, expand, start_order, stop_order

POLL_S = 0.02
TAIL_IN_ERRORS = 10


class StartupError(RuntimeError):
    """A service did not become ready; the message names it and quotes its last output lines."""


@dataclass
class Managed:
    name: str
    spec: ServiceSpec
    process: ServiceProcess
    tracker: RestartTracker
    token: str
    command: list[str]
    """argv as written in the stack file, variables expanded (for messages)."""
    restart_at: float | None = None
    gave_up: bool = False
    exits: list[int] = field(default_factory=list)


def service_env(
    stack: Stack,
    spec: ServiceSpec,
    name: str,
    base_env: Mapping[str, str],
    bus: BusConfig,
    stack_file: str = "",
) -> dict[str, str]:
    """The environment of one service: the supervisor's, the stack's, the service's own, and the
    bus settings every service reads (``SURROGATE_NAMESPACE``, ``SURROGATE_CONNECT``).

    ``SURROGATE_ROUTER`` is the first ``--connect`` endpoint (where the stack's own router listens);
    ``SURROGATE_STACK_FILE`` the stack file's path (the recorder stores it as metadata).
    """
    surrogate = {
        "SURROGATE_NAMESPACE": bus.namespace,
        "SURROGATE_CONNECT": ",".join(bus.connect),
        "SURROGATE_ROUTER": bus.connect[0],
        "SURROGATE_STACK_FILE": stack_file,
    }
    variables = {**base_env, **surrogate}
    env = dict(base_env)
    for key, value in stack.env.items():
        env[key] = variables[key] = expand(value, variables, f"stack env {key}")
    for key, value in spec.env.items():
        env[key] = expand(value, variables, f"service {name!r} env {key}")
    env.update(surrogate)
    env.setdefault("PYTHONUNBUFFERED", "1")
    return env


class Supervisor:
    """Runs one stack. ``open_bus`` opens the session used to watch liveliness tokens."""

    def __init__(
        self,
        stack: Stack,
        bus: BusConfig,
        open_bus: Callable[[BusConfig], Bus],
        out: PrefixedOutput,
        base_env: Mapping[str, str] | None = None,
        stack_file: str = "",
        cwd: str | None = None,
    ) -> None:
        self.stack = stack
        self.cwd = cwd
        self.bus_config = bus
        self._open_bus = open_bus
        self.out = out
        self._bus: Bus | None = None
        self._unwatch: Callable[[], None] | None = None
        self._stopping = False
        self.board = LivelinessBoard(self._on_liveliness)
        env = dict(os.environ if base_env is None else base_env)
        self._forking_thread: threading.Thread | None = None
        self.managed: dict[str, Managed] = {}
        for name in start_order(stack):
            spec = stack.services[name]
            argv_env = service_env(stack, spec, name, env, bus, stack_file)
            argv = [expand(arg, argv_env, f"service {name!r} command") for arg in spec.command]
            self.managed[name] = Managed(
                name=name,
                spec=spec,
                process=ServiceProcess(name, resolve_command(argv), argv_env, out.line, cwd),
                tracker=RestartTracker(spec.restart),
                token=stack.token_of(name),
                command=argv,
            )
        self._tokens = {m.token: m.name for m in self.managed.values()}

    # -- liveliness ------------------------------------------------------------------------------
    def _on_liveliness(self, token: str, alive: bool, absent_for_s: float | None) -> None:
        if self._stopping:
            return
        owner = self._tokens.get(token)
        label = token if owner in (None, token) else f"{token} ({owner})"
        if alive and absent_for_s is not None:
            self.out.say(f"liveliness token {label} is back after {absent_for_s:.2f} s")
        elif alive:
            self.out.say(f"liveliness token {label} appeared")
        else:
            self.out.say(f"liveliness token {label} is gone")

    def _ensure_bus(self) -> None:
        if self._bus is not None:
            return
        try:
            self._bus = self._open_bus(self.bus_config)
        except BusError as exc:
            raise StartupError(f"cannot watch liveliness tokens: {exc}") from None
        self._unwatch = self._bus.watch_liveliness(self.board.update)

    def _close_bus(self) -> None:
        if self._unwatch is not None:
            self._unwatch()
            self._unwatch = None
        if self._bus is not None:
            self._bus.close()
            self._bus = None

    # -- start-up ----------------------------------------------------------------------------------
    def _start(self, m: Managed) -> None:
        if threading.current_thread() is not self._forking_thread:
            # PR_SET_PDEATHSIG fires when the forking *thread* ends: only run()'s thread forks
            raise StartupError(f"{m.name}: services must be started by the thread that runs Supervisor.run")
        try:
            m.process.start()
        except OSError as exc:
            raise StartupError(f"{m.name}: cannot run {m.process.argv}: {exc}") from None
        self.out.say(f"started {m.name} (pid {m.process.pid}): {shlex.join(m.command)}")

    def _failure(self, m: Managed, what: str) -> StartupError:
        m.process.join_output(0.5)
        lines = m.process.last_lines(TAIL_IN_ERRORS)
        tail = "\n".join(f"    {line}" for line in lines) if lines else "    (no output)"
        return StartupError(f"service {m.name!r} {what}; its last output lines:\n{tail}")

    def _wait_ready(self, m: Managed, stop: threading.Event) -> float:
        """Block until ``m`` is ready; returns the time it took [s]."""
        ready = m.spec.ready
        t0 = time.monotonic()

        def exited() -> bool:
            return not m.process.running()

        if ready.wait == "none":
            return 0.0
        if ready.wait == "tcp":
            assert ready.endpoint is not None
            endpoint = expand(ready.endpoint, m.process._env, f"service {m.name!r} ready.endpoint")
            while not tcp_accepts(endpoint):
                if exited():
                    raise self._failure(m, f"exited while starting ({describe_exit(m.process.poll() or 0)})")
                if stop.is_set():
                    raise StartupError("stopped during start-up")
                if time.monotonic() - t0 > ready.timeout_s:
                    raise self._failure(m, f"did not accept TCP connections at {endpoint} within {ready.timeout_s:g} s")
                time.sleep(0.05)
            return time.monotonic() - t0
        self._ensure_bus()
        if not self.board.wait_for(m.token, ready.timeout_s, abort=lambda: exited() or stop.is_set()):
            if stop.is_set():
                raise StartupError("stopped during start-up")
            key = health_key(m.token, self.bus_config.namespace)
            if exited():
                raise self._failure(m, f"exited while starting ({describe_exit(m.process.poll() or 0)})")
            raise self._failure(m, f"did not declare its liveliness token {key} within {ready.timeout_s:g} s")
        return time.monotonic() - t0

    # -- running -----------------------------------------------------------------------------------
    def _check(self, m: Managed) -> None:
        now = time.monotonic()
        if m.restart_at is not None:
            if now >= m.restart_at:
                m.restart_at = None
                try:
                    self._start(m)
                except StartupError as exc:
                    self.out.say(str(exc))
                    m.gave_up = True
            return
        if m.gave_up or m.process.popen is None:
            return
        code = m.process.poll()
        if code is None:
            return
        m.exits.append(code)
        ran_for = m.process.ran_for_s()
        decision = m.tracker.on_exit(code, ran_for)
        if decision.restart:
            m.restart_at = now + decision.delay_s
            self.out.say(f"{m.name} {describe_exit(code)} after {ran_for:.1f} s; {decision.reason}")
        else:
            m.gave_up = True
            self.out.say(f"{m.name} {describe_exit(code)} after {ran_for:.1f} s; not restarting: {decision.reason}")

    def run(self, stop: threading.Event, force: threading.Event | None = None, duration_s: float | None = None) -> int:
        """Start everything, supervise until ``stop`` is set (or ``duration_s`` after all are
        ready), then stop everything. Returns 0, or 1 if start-up failed or a service gave up."""
        force = force or threading.Event()
        self._forking_thread = threading.current_thread()
        # a pipe nobody writes to: services inherit its read end and read EOF once this process
        # is gone and the kernel has closed the write end (services.supervisor.orphan)
        lifeline_read, lifeline_write = os.pipe()
        for m in self.managed.values():
            m.process.lifeline_fd = lifeline_read
        t0 = time.monotonic()
        status = 0
        try:
            for m in self.managed.values():
                if stop.is_set():
                    break
                self._start(m)
                took = self._wait_ready(m, stop)
                if m.spec.ready.wait != "none":
                    self.out.say(f"{m.name} ready in {took:.2f} s")
            if not stop.is_set():
                until = f"; stopping after {duration_s:g} s" if duration_s is not None else "; Ctrl-C stops"
                self.out.say(f"all {len(self.managed)} services ready in {time.monotonic() - t0:.1f} s{until}")
            deadline = None if duration_s is None else time.monotonic() + duration_s
            while not stop.is_set():
                if deadline is not None and time.monotonic() >= deadline:
                    self.out.say(f"{duration_s:g} s elapsed")
                    break
                for m in self.managed.values():
                    self._check(m)
                stop.wait(POLL_S)
            if any(m.gave_up for m in self.managed.values()):
                status = 1
        except (StartupError, StackError) as exc:
            self.out.say(f"error: {exc}")
            status = 1
        finally:
            self.stop_all(force)
            os.close(lifeline_write)
            os.close(lifeline_read)
        return status

    # -- shutdown ----------------------------------------------------------------------------------
    def stop_all(self, force: threading.Event | None = None) -> None:
        """Stop in reverse dependency order, ``stop_last`` services (the recorder) at the end;
        each gets SIGTERM, then SIGKILL after its ``stop_timeout_s``."""
        self._stopping = True
        self._close_bus()
        for name in stop_order(self.stack):
            m = self.managed[name]
            m.restart_at = None
            if not m.process.running():
                continue
            self.out.say(f"stopping {name}")
            code, killed = m.process.stop(m.spec.stop_timeout_s, force)
            how = f"; SIGKILL after {m.spec.stop_timeout_s:g} s" if killed else ""
            self.out.say(f"stopped {name} ({describe_exit(code if code is not None else 0)}{how})")
