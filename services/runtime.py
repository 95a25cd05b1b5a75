"""What every service process shares: flags, the bus, a liveliness token, a heartbeat, and a
clean stop on SIGINT/SIGTERM.

A service is a package with pure modules and a thin ``main.py``::

    def run(bus: Bus, cfg: MyConfig, stop: threading.Event) -> None:  # the loop, testable
        ...

    def main(argv: list[str] | None = None) -> int:
        return service_main("myservice", MyConfig, run, argv, description=__doc__)
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import threading
import types
import typing
from collections.abc import Callable
from typing import TypeVar

from pydantic import BaseModel, ValidationError

from schemas.health import ServiceHealth
from services.bus_api import Bus, BusError
from services.config import BusRole, add_bus_arguments, bus_config_from_args
from services.logs import setup_logging

C = TypeVar("C", bound=BaseModel)
HEARTBEAT_PERIOD_S = 1.0
READY_REMINDER_S = 30.0
"""A service that has not called ``bus.ready()`` this long after starting is told so in its log."""


def _not_ready_yet(bus: Bus, name: str, log: logging.Logger) -> None:
    if not bus.is_ready:
        log.warning(
            "%s has not said it is ready after %.0f s, so its liveliness token is not declared: "
            "call bus.ready() once its subscriptions exist (a ticks() loop does it when it starts)",
            name,
            READY_REMINDER_S,
        )


class Heartbeat:
    """Publishes ``diag/<service>`` about once a second with the bus's rejected/dropped counters."""

    def __init__(self, bus: Bus, service: str, now_ns: Callable[[], int]) -> None:
        self._bus = bus
        self._service = service
        self._now_ns = now_ns
        self._pub = bus.publisher("diag/{service}", service)
        self._stop = threading.Event()
        self.state: str = "running"
        self.detail = ""
        self._thread = threading.Thread(target=self._loop, name=f"{service}-heartbeat", daemon=True)

    def start(self) -> Heartbeat:
        self._thread.start()
        return self

    def beat(self) -> None:
        rejected, dropped = self._bus.counters()
        self._pub.publish(
            ServiceHealth(
                header=self._pub.header(self._now_ns()),
                service=self._service,
                state=self.state,  # type: ignore[arg-type]
                pid=os.getpid(),
                rejected=rejected,
                dropped=dropped,
                detail=self.detail,
            )
        )

    def _loop(self) -> None:
        while not self._stop.wait(HEARTBEAT_PERIOD_S):
            try:
                self.beat()
            except Exception:
                logging.getLogger("surrogate.runtime").exception("heartbeat of %s failed", self._service)

    def stop(self) -> None:
        self._stop.set()


def alive_when_ready(bus: Bus, name: str) -> Callable[[], None]:
    """Declare ``name``'s liveliness token once the service calls ``bus.ready()`` (its
    subscriptions and publishers exist; every ``ticks()`` loop says so when it starts), so a
    message sent the moment the token appears is not lost. Returns the undeclarer."""
    tokens: list[Callable[[], None]] = []
    lock = threading.Lock()
    closed = False

    def declare() -> None:
        with lock:
            if not closed:
                tokens.append(bus.declare_alive(name))

    def undeclare() -> None:
        nonlocal closed
        with lock:
            closed = True
            for token in tokens:
                token()
            tokens.clear()

    bus.when_ready(declare)
    return undeclare


def install_stop_signals(stop: threading.Event) -> None:
    """SIGINT and SIGTERM set ``stop`` (main thread only)."""

    def handler(signum: int, _frame: object) -> None:
        stop.set()

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)


def config_overrides(args: argparse.Namespace, model: type[BaseModel]) -> dict[str, object]:
    """Flag values for fields of ``model`` that were given on the command line."""
    values = vars(args)
    return {name: values[name] for name in model.model_fields if values.get(name) is not None}


def _scalar(annotation: object) -> object:
    """``float | None`` -> ``float`` (an optional field whose ``None`` means "the default"); others unchanged."""
    if typing.get_origin(annotation) not in (typing.Union, types.UnionType):
        return annotation
    args = [a for a in typing.get_args(annotation) if a is not type(None)]
    return args[0] if len(args) == 1 else annotation


def add_config_arguments(parser: argparse.ArgumentParser, model: type[BaseModel]) -> None:
    """One ``--field-name`` flag per scalar field of a service's config model (defaults shown)."""
    group = parser.add_argument_group("service")
    for name, field in model.model_fields.items():
        annotation = _scalar(field.annotation)
        flag = "--" + name.replace("_", "-")
        default = field.get_default(call_default_factory=True)
        help_text = (field.description or "") + f" (default: {default})"
        if annotation is bool:
            group.add_argument(flag, dest=name, action=argparse.BooleanOptionalAction, default=None, help=help_text)
        elif annotation in (int, float, str):
            group.add_argument(flag, dest=name, type=annotation, default=None, help=help_text)  # type: ignore[arg-type]


def service_main(
    name: str,
    config_model: type[C],
    run: Callable[[Bus, C, threading.Event], None],
    argv: list[str] | None = None,
    description: str | None = None,
    extra_arguments: Callable[[argparse.ArgumentParser], None] | None = None,
    role: BusRole = "service",
    block_latest: bool = False,
) -> int:
    """Parse flags, open the Zenoh bus (as ``role``: see :class:`services.config.BusConfig`),
    declare liveliness, beat, run until stopped. Loops on sim time use :func:`services.ticks.ticks`
    and the bus's one clock (``bus.sim_clock()``)."""
    parser = argparse.ArgumentParser(
        prog=f"surrogate {name}", description=description, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_config_arguments(parser, config_model)
    add_bus_arguments(parser)
    parser.add_argument("--log-level", default=None, help="DEBUG, INFO, WARNING (env SURROGATE_LOG)")
    if extra_arguments is not None:
        extra_arguments(parser)
    args = parser.parse_args(argv)
    log = setup_logging(name, args.log_level)
    try:
        cfg = config_model(**config_overrides(args, config_model))
    except ValidationError as exc:
        parser.error(f"invalid configuration: {exc}")
    from services.bus import open_bus  # imported here so pure modules never pull zenoh in

    stop = threading.Event()
    install_stop_signals(stop)
    try:
        bus = open_bus(bus_config_from_args(args, role).model_copy(update={"block_latest": block_latest}))
    except BusError as exc:
        log.error("%s", exc)
        return 2
    with bus:
        undeclare = alive_when_ready(bus, name)
        from services.supervisor.orphan import watch_orphaning

        stop_watching = watch_orphaning(stop.set, bus.cfg.connect)  # supervisor gone, or the router for good
        clock = bus.sim_clock()
        heartbeat = Heartbeat(bus, name, clock.now_ns).start()
        reminder = threading.Timer(READY_REMINDER_S, _not_ready_yet, (bus, name, log))
        reminder.daemon = True
        reminder.start()
        log.info("%s up (pid %d, %s)", name, os.getpid(), bus.cfg.describe())
        try:
            run(bus, cfg, stop)
        finally:
            reminder.cancel()
            heartbeat.stop()
            stop_watching()
            undeclare()
            log.info("%s stopped", name)
    return 0
