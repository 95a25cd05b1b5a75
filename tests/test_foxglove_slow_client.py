"""``surrogate foxglove`` on a real router with an image cap below the publisher's rate: a client
gets each image key at most at the cap (Zenoh downsamples it before the bridge sees it), and a
client that stops reading and resumes gets the newest message of each channel again."""

from __future__ import annotations

import asyncio
import os
import subprocess
import threading
import time
from collections.abc import Iterator

import cv2
import numpy as np
import pytest
from conftest import REPO, free_port, surrogate_command, wait_for_port
from foxglove_client import FoxgloveClient

from schemas.foxglove import CompressedImage
from schemas.registry import topic
from schemas.robot import JointState
from services.bus import open_bus
from services.config import BusConfig

CAP_HZ = 5.0
JOINTS, VIEW = (topic(name).key("surrogate") for name in ("sim/joint_states", "ui/view"))


class Publisher(threading.Thread):
    """Joint states at ~100 Hz and the HMD view at ~50 Hz, sim time 10 ms a step; remembers the
    newest stamp sent on each key."""

    def __init__(self, cfg: BusConfig) -> None:
        super().__init__(daemon=True)
        self.cfg, self.stop = cfg, threading.Event()
        self.newest: dict[str, int] = {}
        self.views_sent = 0

    def run(self) -> None:
        rng = np.random.default_rng(0)
        jpeg = cv2.imencode(".jpg", rng.integers(0, 255, (240, 320, 3), dtype=np.uint8))[1].tobytes()
        with open_bus(self.cfg) as bus:
            joints, view = bus.publisher("sim/joint_states"), bus.publisher("ui/view")
            undeclare = bus.declare_alive(topic("ui/view").publisher)  # image keys are advertised with it
            i = 0
            while not self.stop.is_set():
                stamp = 1_000_000_000 + i * 10_000_000
                joints.publish(JointState(header=joints.header(stamp, "base"), name=["neck_pitch"], position=[0.0]))
                self.newest[JOINTS] = stamp
                if i % 2 == 0:
                    header = view.header(stamp, "hmd")
                    view.publish(CompressedImage(**CompressedImage.stamp_fields(header), format="jpeg", data=jpeg))  # type: ignore[arg-type]
                    self.newest[VIEW] = stamp
                    self.views_sent += 1
                i += 1
                time.sleep(0.01)
            undeclare()


@pytest.fixture(scope="module")
def capped_stack() -> Iterator[tuple[int, Publisher]]:
    router_port, ws_port = free_port(), free_port()
    endpoint = f"tcp/127.0.0.1:{router_port}"
    env = {**os.environ, "SURROGATE_CONNECT": endpoint, "SURROGATE_LOG": "WARNING"}
    router = subprocess.Popen(surrogate_command("router", "--listen", endpoint), cwd=REPO, env=env)
    bridge = subprocess.Popen(
        surrogate_command("foxglove", "--port", str(ws_port), "--assets-port", "0", "--max-image-rate-hz", str(CAP_HZ)),
        cwd=REPO,
        env=env,
    )
    publisher = Publisher(BusConfig(connect=(endpoint,)))
    try:
        wait_for_port(router_port, timeout=60)
        wait_for_port(ws_port, timeout=120)
        publisher.start()
        yield ws_port, publisher
    finally:
        publisher.stop.set()
        if publisher.is_alive():
            publisher.join(timeout=10)
        for proc in (bridge, router):
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


async def _subscribed(port: int, keys: tuple[str, ...]) -> tuple[FoxgloveClient, dict[int, str]]:
    client = await FoxgloveClient.connect(f"ws://127.0.0.1:{port}")
    deadline = time.monotonic() + 60
    while not all(client.channel_by_topic(k) for k in keys):
        assert time.monotonic() < deadline, f"channels {keys} never advertised"
        await client.receive(0.5)
    subs = {}
    for key in keys:
        channel = client.channel_by_topic(key)
        assert channel is not None
        subs[await client.subscribe(channel["id"])] = key
    return client, subs


def test_an_image_key_reaches_a_client_at_most_at_the_cap(capped_stack: tuple[int, Publisher]) -> None:
    port, publisher = capped_stack

    async def session() -> tuple[int, int, float]:
        client, _ = await _subscribed(port, (VIEW,))
        while not client.messages:  # the on-demand subscription is in place
            await client.receive(1.0)
        client.messages.clear()
        sent_before, started = publisher.views_sent, time.monotonic()
        while time.monotonic() - started < 4.0:
            await client.receive(0.2)
        window = time.monotonic() - started
        await client.ws.close()
        return len(client.messages), publisher.views_sent - sent_before, window

    got, sent, window = asyncio.run(session())
    assert sent > 3 * CAP_HZ * window, f"the publisher sent only {sent} views in {window:.1f} s: no test of the cap"
    assert 1 <= got <= CAP_HZ * window + 2, f"{got} views in {window:.1f} s with a {CAP_HZ} Hz cap ({sent} sent)"


def test_a_client_that_stalls_gets_the_newest_of_each_channel_when_it_resumes(
    capped_stack: tuple[int, Publisher],
) -> None:
    port, publisher = capped_stack

    async def session() -> None:
        client, subs = await _subscribed(port, (JOINTS, VIEW))
        while {subs[m.subscription_id] for m in client.messages} != {JOINTS, VIEW}:
            await client.receive(1.0)
        await asyncio.sleep(4.0)  # reads nothing: the socket and the bridge's queue for it fill up
        resumed_at = dict(publisher.newest)
        client.messages.clear()
        deadline = time.monotonic() + 30
        newest: dict[str, int] = {}
        while any(newest.get(k, 0) < resumed_at[k] for k in (JOINTS, VIEW)):
            assert time.monotonic() < deadline, f"after resuming, newest {newest} never reached {resumed_at}"
            await client.receive(0.5)
            for m in client.messages:
                key = subs[m.subscription_id]
                assert m.log_time_ns > newest.get(key, 0), f"{key} out of order after resuming"
                newest[key] = m.log_time_ns
            client.messages.clear()
        await client.ws.close()

    asyncio.run(session())
