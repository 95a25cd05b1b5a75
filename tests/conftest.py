"""Shared fixtures: a real Zenoh router on a free loopback port, and bus configs pointing at it."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from services.config import BusConfig

REPO = Path(__file__).resolve().parents[1]
ROUTER_START_TIMEOUT_S = 60.0
"""How long a test router may take to listen: ~1 s quiet, over 10 s at load 25-30 (seen)."""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_for_port(port: int, timeout: float = 10.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.05)
    raise TimeoutError(f"nothing listening on 127.0.0.1:{port} after {timeout} s")


def surrogate_command(*args: str) -> list[str]:
    """``surrogate ARGS`` run with this interpreter (works without the console script on PATH)."""
    return [sys.executable, "-m", "services.cli", *args]


@pytest.fixture()
def router() -> Iterator[BusConfig]:
    """A real router process on a fresh port; yields the client config for it."""
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    proc = subprocess.Popen(
        surrogate_command("router", "--listen", endpoint),
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        env={**os.environ, "SURROGATE_LOG": "WARNING"},
    )
    try:
        wait_for_port(port, timeout=ROUTER_START_TIMEOUT_S)
        yield BusConfig(connect=(endpoint,), role="evaluator")  # tests read ground truth to check the stack
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@pytest.fixture()
def bus_env(router: BusConfig) -> dict[str, str]:
    """Environment for child processes so they connect to the test router."""
    return {
        **os.environ,
        "SURROGATE_CONNECT": ",".join(router.connect),
        "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"),
    }
