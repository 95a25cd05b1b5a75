"""The experiment harness: one way for every experiment to run a stack, watch it, and score it.

An experiment describes its stack in code (:class:`RunSpec`: services as stack-file entries), and
:func:`run_stack` does the rest the same way for all of them:

- starts the stack through :class:`services.supervisor.supervisor.Supervisor` on a router of its
  own (a free loopback port), every service its own process, nothing restarted (a crash is a
  failure, not something to paper over), logs in ``<out>/<name>/logs.txt``;
- in lockstep by default: the master (``sim --lockstep`` or the clock source) waits for the
  participants the spec names before its first tick, and for their answers at every tick, so
  the run does not depend on the machine's load;
- records everything to ``<out>/<name>/<name>.mcap`` (the recorder is part of every run);
- prints progress (sim time, real-time factor, what the experiment's ``progress`` adds) while
  it waits for ``done``;
- ends with :class:`RunFailed` naming the part when a service exits that should not have
  (or with a non-zero status), or the run times out.

Scores come from the recording (:func:`read_recording`), so any recording can be rescored.
"""

from __future__ import annotations

import io
import logging
import os
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from schemas.base import Message
from schemas.registry import topic_for_key
from services.bus_api import Bus
from services.clock import SimClock
from services.config import BusConfig
from services.experiments.ports import free_port
from services.supervisor.logs import PrefixedOutput
from services.supervisor.stack import Readiness, RestartPolicy, ServiceSpec, Stack
from services.supervisor.supervisor import Supervisor

log = logging.getLogger("surrogate.experiment")
REPO = Path(__file__).resolve().parents[2]
NO_RESTART = RestartPolicy(policy="never")


class RunFailed(RuntimeError):
    """A run that did not complete: a part crashed or gave up, or it ran out of time."""


def service(
    *command: str,
    depends_on: tuple[str, ...] = ("router", "recorder"),
    ready_timeout_s: float = 60.0,
    stop_timeout_s: float = 10.0,
) -> ServiceSpec:
    """A stack entry for an experiment: never restarted, ready on its liveliness token."""
    return ServiceSpec(
        command=list(command),
        depends_on=list(depends_on),
        ready=Readiness(timeout_s=ready_timeout_s),
        restart=NO_RESTART,
        stop_timeout_s=stop_timeout_s,
    )


@dataclass
class RunSpec:
    """One run of a stack. ``services`` excludes the router and the recorder (always there)."""

    name: str
    services: dict[str, ServiceSpec]
    out_dir: Path
    may_exit: tuple[str, ...] = ()
    """Services whose exit with status 0 is part of the run (the user finishing its script)."""
    env: dict[str, str] = field(default_factory=dict)
    wall_timeout_s: float = 3600.0
    lockstep: bool = True
    """Every service's bus in lockstep mode (``SURROGATE_LOCKSTEP=1``); the master needs ``--lockstep`` too."""
    recorder_args: tuple[str, ...] = ()
    """Extra ``surrogate record`` flags (``--decimate 'sim/camera/*=5'``); experiments record everything."""

    @property
    def run_dir(self) -> Path:
        return self.out_dir / self.name

    @property
    def recording(self) -> Path:
        return self.run_dir / f"{self.name}.mcap"


@dataclass
class RunContext:
    """What ``done`` and ``progress`` see while the run goes on."""

    bus: Bus
    clock: SimClock
    supervisor: Supervisor
    wall_start: float

    def exited(self, name: str) -> int | None:
        """The exit status of service ``name`` if it has exited (its first exit), else ``None``."""
        exits = self.supervisor.managed[name].exits
        return exits[0] if exits else None


@dataclass(frozen=True)
class RunOutcome:
    recording: Path
    wall_s: float
    sim_s: float
    log_file: Path

    @property
    def real_time_factor(self) -> float:
        return self.sim_s / self.wall_s if self.wall_s > 0 else 0.0


def build_stack(spec: RunSpec) -> Stack:
    router = ServiceSpec(
        command=["surrogate", "router", "--listen", "${SURROGATE_ROUTER}"],
        ready=Readiness(wait="tcp", endpoint="${SURROGATE_ROUTER}", timeout_s=30),
        restart=NO_RESTART,
        stop_timeout_s=3,
    )
    recorder = ServiceSpec(
        command=["surrogate", "record", "--out", str(spec.recording.resolve()), *spec.recorder_args],
        depends_on=["router"],
        restart=NO_RESTART,
        stop_timeout_s=30,
        stop_last=True,
    )
    env = {"SURROGATE_LOG": "INFO", "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"), **spec.env}
    if spec.lockstep:
        env["SURROGATE_LOCKSTEP"] = "1"
    return Stack(
        name=spec.name,
        description=f"experiment run {spec.name}",
        working_dir=".",
        env=env,
        services={"router": router, "recorder": recorder, **spec.services},
    )


def run_stack(
    spec: RunSpec,
    done: Callable[[RunContext], bool],
    progress: Callable[[RunContext], str] | None = None,
    progress_every_s: float = 5.0,
    stream: io.TextIOBase | None = None,
) -> RunOutcome:
    """Run ``spec`` until ``done(ctx)``; raises :class:`RunFailed` naming what went wrong."""
    from services.bus import open_bus

    spec.run_dir.mkdir(parents=True, exist_ok=True)
    if spec.recording.exists():
        spec.recording.unlink()
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    stack = build_stack(spec)
    log_file = spec.run_dir / "logs.txt"
    out = stream or sys.stdout
    with open(log_file, "w") as log_stream:
        output = PrefixedOutput(stack.services, log_stream, colour=False)
        supervisor = Supervisor(
            stack, BusConfig(connect=(endpoint,), wait_for_router_s=30.0), open_bus, output, cwd=str(REPO)
        )
        stop = threading.Event()
        thread = threading.Thread(target=supervisor.run, args=(stop,), name="supervisor", daemon=True)
        wall_start = time.monotonic()
        thread.start()
        failure: str | None = None
        sim_s = 0.0
        try:
            _wait_until_started(supervisor, thread, spec, log_file)
            with open_bus(BusConfig(connect=(endpoint,), role="evaluator", wait_for_router_s=30.0)) as bus:
                ctx = RunContext(bus, bus.sim_clock(), supervisor, wall_start)
                next_progress = time.monotonic() + progress_every_s
                while True:
                    failure = _failure(ctx, spec, log_file)
                    if failure is not None:
                        break
                    if done(ctx):
                        break
                    if time.monotonic() - wall_start > spec.wall_timeout_s:
                        failure = f"{spec.name}: no result within {spec.wall_timeout_s:.0f} s of wall time"
                        break
                    if time.monotonic() >= next_progress:
                        next_progress += progress_every_s
                        elapsed = time.monotonic() - wall_start
                        extra = f", {progress(ctx)}" if progress is not None else ""
                        print(
                            f"  [{spec.name}] sim t = {ctx.clock.now_s():.1f} s after {elapsed:.0f} s{extra}",
                            file=out,
                            flush=True,
                        )
                    time.sleep(0.1)
                sim_s = ctx.clock.now_s()
        finally:
            stop.set()
            thread.join(timeout=120)
    wall_s = time.monotonic() - wall_start
    if failure is not None:
        raise RunFailed(failure)
    recorder = supervisor.managed["recorder"].process.poll()
    if recorder != 0:
        raise RunFailed(
            f"{spec.name}: the recorder ended with status {recorder}, its file may be incomplete; {_tail(log_file, 'recorder')}"
        )
    return RunOutcome(spec.recording, wall_s, sim_s, log_file)


def _wait_until_started(supervisor: Supervisor, thread: threading.Thread, spec: RunSpec, log_file: Path) -> None:
    """Until every service is running (the supervisor says so in its log) or start-up failed."""
    deadline = time.monotonic() + 600
    while time.monotonic() < deadline:
        if all(m.process.running() for m in supervisor.managed.values()):
            return
        if not thread.is_alive():
            raise RunFailed(f"{spec.name}: the stack did not start; {_tail(log_file)}")
        for m in supervisor.managed.values():
            if m.exits and m.name not in spec.may_exit:
                raise RunFailed(
                    f"{spec.name}: {m.name} exited during start-up (status {m.exits[0]}); {_tail(log_file)}"
                )
        time.sleep(0.1)
    raise RunFailed(f"{spec.name}: services not all started after 600 s; {_tail(log_file)}")


def _failure(ctx: RunContext, spec: RunSpec, log_file: Path) -> str | None:
    for m in ctx.supervisor.managed.values():
        if not m.exits:
            continue
        code = m.exits[0]
        if m.name in spec.may_exit and code == 0:
            continue
        how = f"was killed by signal {-code}" if code < 0 else f"exited with status {code}"
        return f"{spec.name}: service {m.name!r} {how} during the run; {_tail(log_file, m.name)}"
    return None


def _tail(log_file: Path, name: str | None = None, lines: int = 8) -> str:
    try:
        text = log_file.read_text().splitlines()
    except OSError:
        return f"see {log_file}"
    if name is not None:
        text = [line for line in text if line.startswith(f"[{name}") or line.startswith("[up")]
    tail = "\n    ".join(text[-lines:])
    return f"last lines of {log_file}:\n    {tail}"


# -- reading a recording back ------------------------------------------------------------------------
@dataclass(frozen=True)
class Recorded:
    key: str
    topic: str
    """The registry topic name (``sim/joint_states``)."""
    param: str | None
    message: Message
    log_time_ns: int


def read_recording(
    path: Path, topics: set[str] | None = None, types: tuple[type[Message], ...] | None = None
) -> Iterator[Recorded]:
    """Every valid message of a recording (official MCAP reader), decoded into its model, in log
    order; ``topics`` keeps only those registry topic names, ``types`` only those message types.
    Invalid samples are skipped."""
    from services.codec import DecodeError, decode
    from services.replay.source import read_messages, recorded_namespace

    namespace = recorded_namespace(path)
    for item in read_messages(path):
        if item.invalid:
            continue
        try:
            name = topic_for_key(item.key, namespace).name
        except LookupError:
            continue
        if topics is not None and name not in topics:
            continue
        if types is not None and topic_for_key(item.key, namespace).model not in types:
            continue
        try:
            decoded = decode(item.key, item.data, namespace)
        except DecodeError:
            continue
        yield Recorded(item.key, name, decoded.param, decoded.message, item.log_time_ns)
