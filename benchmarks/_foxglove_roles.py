"""The child processes and helpers of ``benchmarks/foxglove_bridge.py``: a Foxglove client that
reads everything or nothing, a bus probe stamping arrivals, and a wait for a whole stack."""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import re
import signal
import threading
import time
from pathlib import Path

from schemas.registry import topic

KEYS = (topic("sim/joint_states").name, topic("sim/camera/rgb").name)
STAMP = re.compile(rb'"header":\{"stamp_ns":(\d+)')


def full_key(name: str) -> str:
    return topic(name).key("surrogate")


def ws_client(port: int, ready: Path, reading: bool) -> None:
    """Subscribe to both keys' channels, say so in ``ready``, then read everything (``reading``)
    or nothing (the parent SIGSTOPs this process)."""
    from foxglove_client import FoxgloveClient

    async def session() -> None:
        client = await FoxgloveClient.connect(f"ws://127.0.0.1:{port}")
        deadline = time.monotonic() + 60
        while not all(client.channel_by_topic(full_key(k)) for k in KEYS):
            if time.monotonic() > deadline:
                raise RuntimeError("the bridge did not advertise the benchmark keys")
            await client.receive(0.5)
        for k in KEYS:
            channel = client.channel_by_topic(full_key(k))
            assert channel is not None
            await client.subscribe(channel["id"])
        await client.receive(2.0)
        ready.write_text("subscribed")
        while reading:
            await client.ws.recv()
        await asyncio.sleep(3600)

    asyncio.run(session())


def bus_probe(out: Path) -> None:
    """Arrival time at a plain bus subscriber of every sample of ``KEYS``, by (key, stamp)."""
    from services.bus import open_bus
    from services.config import bus_config_from_args

    cfg = bus_config_from_args(argparse.Namespace(connect=None, listen=None, namespace=None, zenoh_config=None))
    arrivals: list[tuple[str, int, int]] = []

    def on_sample(key: str, payload: bytes) -> None:
        now = time.monotonic_ns()
        found = STAMP.search(payload, 0, 512)
        if found:
            arrivals.append((key, int(found.group(1)), now))

    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    with open_bus(cfg) as bus:
        for k in KEYS:
            bus.subscribe_raw(k, on_sample)
        bus.declare_alive("bench_foxglove_probe")
        while not stop.wait(0.2):
            pass
        out.write_text(json.dumps(arrivals))
    os._exit(0)


DEMO_SERVICES = {"sim", "camera", "vision", "ui", "eeg", "ssvep", "user", "foxglove"}


def wait_for_services(endpoint: str, names: set[str], timeout_s: float) -> None:
    """Until every service of the stack has its liveliness token (the stack is fully up)."""
    from services.bus import open_bus
    from services.config import BusConfig

    with open_bus(BusConfig(connect=(endpoint,))) as bus:
        deadline = time.monotonic() + timeout_s
        while not names <= (alive := bus.alive_services(timeout=1.0)):
            if time.monotonic() > deadline:
                raise RuntimeError(f"the demo stack did not come up: {sorted(names - alive)} missing")
            time.sleep(1.0)
