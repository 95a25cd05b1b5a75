"""Configuration shared by every service: how to reach the bus, and how flags and environment
variables override the defaults in code.

Precedence: command-line flag > environment variable (``SURROGATE_*``) > default.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from schemas.registry import DEFAULT_NAMESPACE, check_namespace
from services.bus_api import BusError

DEFAULT_ROUTER = "tcp/127.0.0.1:7447"
BusRole = Literal["service", "evaluator", "user_standin"]
"""What a session may read: ``service`` (control, planning, vision, ...) never subscribes to
evaluation-only keys (``truth/*``, ``user/attention``); ``evaluator`` (experiments, the recorder,
introspection tools) and ``user_standin`` (the simulated user and its EEG) may."""


class BusConfig(BaseModel):
    """Where the Zenoh router is and which namespace this run uses."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    connect: tuple[str, ...] = (DEFAULT_ROUTER,)
    listen: tuple[str, ...] = ()
    namespace: str = DEFAULT_NAMESPACE
    mode: Literal["client", "peer"] = "client"
    config_file: Path | None = None
    wait_for_router_s: float = Field(default=5.0, ge=0)
    role: BusRole = "service"
    lockstep: bool = False
    """Publish every key blocking, on one priority lane (env ``SURROGATE_LOCKSTEP=1``): what a
    lockstep run needs so that each tick arrives after everything sent before it."""
    block_latest: bool = False
    """Publish ``latest`` keys blocking too, as lossless ones are: for a bulk publisher that wants
    every message delivered (replay), not for a control loop (a stalled subscriber would slow it)."""
    ingress_rate_caps: dict[str, float] = {}
    """Full key → the most samples a second this session receives of it, each key on its own
    (Zenoh's ``downsampling`` interceptor on ingress, see :func:`services.bus.client_config`): the
    samples above the cap are dropped inside Zenoh before any Python code runs, and no other
    session of the router loses one. Used by the Foxglove bridge's image session."""

    @field_validator("ingress_rate_caps")
    @classmethod
    def _check_caps(cls, value: dict[str, float]) -> dict[str, float]:
        bad = {key: hz for key, hz in value.items() if not hz > 0}
        if bad:
            raise ValueError(f"an ingress rate cap must be > 0 Hz, got {bad}")
        return value

    @field_validator("namespace")
    @classmethod
    def _check_namespace(cls, value: str) -> str:
        check_namespace(value)
        return value

    def describe(self) -> str:
        return f"mode {self.mode}, connect {list(self.connect)}, namespace {self.namespace!r}"


def add_bus_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--connect/--listen/--namespace/--zenoh-config`` to a service's parser."""
    group = parser.add_argument_group("bus")
    group.add_argument(
        "--connect",
        action="append",
        metavar="ENDPOINT",
        help=f"Zenoh router endpoint (repeatable; env SURROGATE_CONNECT, comma-separated; default {DEFAULT_ROUTER})",
    )
    group.add_argument("--listen", action="append", metavar="ENDPOINT", help="endpoint to listen on (repeatable)")
    group.add_argument(
        "--namespace",
        help=f"key prefix shared by one run (env SURROGATE_NAMESPACE; default {DEFAULT_NAMESPACE!r})",
    )
    group.add_argument(
        "--zenoh-config",
        type=Path,
        help=f"a Zenoh JSON5 config file to start from, e.g. the service's credentials (env {ZENOH_CONFIG_ENV})",
    )


class ZenohConfigError(BusError, ValueError):
    """The Zenoh config file a flag or ``SURROGATE_ZENOH_CONFIG`` names is not there (a
    ``BusError``, so a service reports it and exits 2 as when the router is unreachable)."""


ZENOH_CONFIG_ENV = "SURROGATE_ZENOH_CONFIG"
"""Environment variable naming a service's Zenoh client config file (what ``--zenoh-config``
gives): how a stack hands each service its credentials (``surrogate acl generate``)."""


def zenoh_config_from_env(flag: Path | None = None) -> Path | None:
    """``flag`` if given, else the file named by ``SURROGATE_ZENOH_CONFIG`` (unset or empty: none).

    Raises :class:`ZenohConfigError` naming the variable when the file does not exist."""
    if flag is not None:
        path, source = flag, "--zenoh-config"
    else:
        value = os.environ.get(ZENOH_CONFIG_ENV, "")
        if not value:
            return None
        path, source = Path(value), ZENOH_CONFIG_ENV
    if not path.is_file():
        raise ZenohConfigError(
            f"{source} names {str(path)!r}, which is not a file; expected a Zenoh JSON5 client config"
        )
    return path


def bus_config_from_args(args: argparse.Namespace, role: BusRole = "service") -> BusConfig:
    env_connect = os.environ.get("SURROGATE_CONNECT")
    connect = args.connect or (env_connect.split(",") if env_connect else [DEFAULT_ROUTER])
    return BusConfig(
        connect=tuple(connect),
        listen=tuple(args.listen or ()),
        namespace=args.namespace or os.environ.get("SURROGATE_NAMESPACE", DEFAULT_NAMESPACE),
        config_file=zenoh_config_from_env(args.zenoh_config),
        role=role,
        lockstep=os.environ.get("SURROGATE_LOCKSTEP", "") not in ("", "0"),
    )
