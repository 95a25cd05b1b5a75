"""Helpers for the access-control tests: a generated deployment, a router running it, and Zenoh
client configs with or without credentials and certificates."""

from __future__ import annotations

import json
import os
import subprocess
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from conftest import REPO, free_port, surrogate_command, wait_for_port

from services.config import BusConfig


def client_config(tmp: Path, name: str, credentials: Path | None = None, tls: dict[str, str] | None = None) -> Path:
    """A client config file: the generated credentials (or none), plus TLS settings if given."""
    config = json.loads(credentials.read_text()) if credentials is not None else {}
    if tls:
        config.setdefault("transport", {})["link"] = {"tls": tls}
    path = tmp / f"{name}.json5"
    path.write_text(json.dumps(config))
    return path


@contextmanager
def acl_router(config: Path, log: Path, *extra_listen: str) -> Iterator[str]:
    """The router of a generated config on a free loopback port (refusals logged to ``log``);
    yields its ``tcp/`` endpoint."""
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    listen = [a for e in (endpoint, *extra_listen) for a in ("--listen", e)]
    with log.open("w") as out:
        proc = subprocess.Popen(
            surrogate_command("router", "--config", str(config), "--log-refusals", *listen),
            cwd=REPO,
            stdout=out,
            stderr=subprocess.STDOUT,
            env={**os.environ, "SURROGATE_LOG": "WARNING", "NO_COLOR": "1"},
        )
        try:
            wait_for_port(port)
            yield endpoint
        finally:
            proc.terminate()
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def bus_config(endpoint: str, config_file: Path | None, wait_s: float = 5.0) -> BusConfig:
    return BusConfig(connect=(endpoint,), config_file=config_file, role="evaluator", wait_for_router_s=wait_s)
