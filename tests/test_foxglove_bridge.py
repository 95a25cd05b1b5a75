"""``surrogate foxglove`` as its own process on a real router, watched by a real WebSocket client
speaking the Foxglove protocol: channels for the live keys with their registered schemas,
messages that validate against them with the sim-time stamp as log time, nothing sent that
nobody subscribed to, assets through ``fetchAsset``, and a client that vanishes or stalls
is survived."""

from __future__ import annotations

import asyncio
import json
import os
import subprocess
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import cv2
import jsonschema
import numpy as np
import pytest
from conftest import REPO, free_port, surrogate_command, wait_for_port
from foxglove_client import FoxgloveClient

from schemas.base import Pose
from schemas.foxglove import CompressedImage, FrameTransform, FrameTransforms, PoseInFrame, Time
from schemas.registry import topic, topic_for_key
from schemas.robot import JointState
from services.bus import open_bus
from services.config import BusConfig
from services.foxglove.assets import package_url
from services.recorder.channels import json_schema_bytes

KEYS = {
    "joints": ("sim/joint_states", None),
    "view": ("ui/view", None),
    "tf": ("sim/tf", None),
    "truth": ("truth/{entity}", "base"),
}


def _publish_until(cfg: BusConfig, stop: threading.Event) -> None:
    """Joint states at ~100 Hz, the HMD view, transforms and a ground-truth pose at ~10 Hz, sim
    time advancing 10 ms a sample; a bad payload and a key outside the registry (which the bridge
    does not subscribe to) now and then."""
    jpeg = cv2.imencode(".jpg", np.full((48, 64, 3), 120, np.uint8))[1].tobytes()
    with open_bus(cfg) as bus:
        pubs = {name: bus.publisher(t, param) for name, (t, param) in KEYS.items()}
        undeclare = bus.declare_alive(
            topic("ui/view").publisher
        )  # the bridge advertises image keys with their publisher
        i = 0
        while not stop.is_set():
            stamp = 1_000_000_000 + i * 10_000_000
            p = pubs["joints"]
            p.publish(JointState(header=p.header(stamp, "base"), name=["neck_pitch"], position=[0.01 * i]))
            if i % 10 == 0:
                p = pubs["view"]
                header = p.header(stamp, "hmd")
                p.publish(CompressedImage(**CompressedImage.stamp_fields(header), format="jpeg", data=jpeg))  # type: ignore[arg-type]
                p = pubs["tf"]
                tf = FrameTransform(
                    timestamp=Time.from_ns(stamp),
                    parent_frame_id="world",
                    child_frame_id="odom",
                    translation=Pose().position,
                    rotation=Pose().orientation,
                )
                p.publish(FrameTransforms(header=p.header(stamp), transforms=[tf]))
                p = pubs["truth"]
                p.publish(PoseInFrame(**PoseInFrame.stamp_fields(p.header(stamp, "world")), pose=Pose()))  # type: ignore[arg-type]
                bus.put_raw(pubs["joints"].key, b'{"header": "not a header"}')
                bus.put_raw(f"{bus.namespace}/not/in/the/registry", b"{}")
            i += 1
            time.sleep(0.01)
        undeclare()


@pytest.fixture(scope="module")
def stack(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[int, Path, BusConfig]]:
    """Router, bridge (its log in a file) and a publisher thread; yields (port, log, bus config)."""
    router_port, ws_port = free_port(), free_port()
    endpoint = f"tcp/127.0.0.1:{router_port}"
    log_path = tmp_path_factory.mktemp("foxglove") / "bridge.log"
    env = {**os.environ, "SURROGATE_CONNECT": endpoint, "SURROGATE_LOG": "INFO"}
    router = subprocess.Popen(surrogate_command("router", "--listen", endpoint), cwd=REPO, env=env)
    with log_path.open("wb") as log_file:
        bridge = subprocess.Popen(
            surrogate_command("foxglove", "--port", str(ws_port), "--assets-port", "0"),
            cwd=REPO,
            env=env,
            stdout=log_file,
            stderr=subprocess.STDOUT,
        )
    stop = threading.Event()
    cfg = BusConfig(connect=(endpoint,), role="evaluator")
    publisher = threading.Thread(target=_publish_until, args=(cfg, stop), daemon=True)
    try:
        wait_for_port(router_port, timeout=60)  # the machine may be loaded: give it time
        wait_for_port(ws_port, timeout=120)
        publisher.start()
        yield ws_port, log_path, cfg
    finally:
        stop.set()
        if publisher.is_alive():
            publisher.join(timeout=10)
        for proc in (bridge, router):
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


async def _until(client: FoxgloveClient, done, timeout_s: float, what: str) -> None:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout_s
    while not done():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        await client.receive(timeout_s=0.5)


def _full_key(name: str, param: str | None) -> str:
    return topic(name).key("surrogate", param)


def test_a_foxglove_client_sees_typed_channels_and_valid_messages_on_sim_time(
    stack: tuple[int, Path, BusConfig],
) -> None:
    port, log_path, _ = stack

    async def session() -> None:
        client = await FoxgloveClient.connect(f"ws://127.0.0.1:{port}")
        assert client.ws.subprotocol in ("foxglove.sdk.v1", "foxglove.websocket.v1")
        wanted = {_full_key(n, p): n for n, p in KEYS.values()}
        await _until(client, lambda: all(client.channel_by_topic(k) for k in wanted), 60, f"channels {sorted(wanted)}")
        assert "assets" in client.server_info["capabilities"]
        for key, name in wanted.items():
            channel = client.channel_by_topic(key)
            assert channel is not None
            model = topic(name).model
            assert channel["schemaName"] == model.schema_name, key
            assert channel["schemaEncoding"] == "jsonschema" and channel["encoding"] == "json"
            assert json.loads(channel["schema"]) == json.loads(json_schema_bytes(model))
        assert client.channel_by_topic("surrogate/not/in/the/registry") is None
        for channel in client.channels.values():  # every live key, the bridge's own heartbeat too
            model = topic_for_key(channel["topic"]).model
            assert channel["schemaName"] == model.schema_name, channel["topic"]
            assert json.loads(channel["schema"]) == json.loads(json_schema_bytes(model)), channel["topic"]

        subs = {}
        for name in ("sim/joint_states", "ui/view"):
            channel = client.channel_by_topic(_full_key(name, None))
            assert channel is not None
            subs[await client.subscribe(channel["id"])] = channel

        def counts() -> dict[str, int]:
            seen = {c["topic"]: 0 for c in subs.values()}
            for m in client.messages:
                seen[subs[m.subscription_id]["topic"]] += 1
            return seen

        await _until(client, lambda: counts()[_full_key("ui/view", None)] >= 3, 60, "3 HMD views")
        assert counts()[_full_key("sim/joint_states", None)] >= 20
        for m in client.messages:
            assert m.subscription_id in subs, "a message on a channel nobody subscribed to"
            message = json.loads(m.payload)
            jsonschema.validate(message, json.loads(subs[m.subscription_id]["schema"]))
            assert m.log_time_ns == message["header"]["stamp_ns"], "log time is not the sim-time stamp"

        await client.fetch_asset(package_url(), request_id=7)
        await client.fetch_asset("package://iCub/../../../etc/passwd", request_id=8)
        await _until(client, lambda: {7, 8} <= set(client.assets), 30, "asset responses")
        status, _, urdf = client.assets[7]
        assert status == 0 and b"<robot" in urdf and b"package://iCub/meshes/" in urdf
        assert client.assets[8][0] == 1, "a path outside the package was served"
        await client.ws.close()

    asyncio.run(session())
    log = log_path.read_text()
    assert "not forwarded (1 on this key): surrogate/sim/joint_states: invalid JointState" in log, (
        "bad joint state unreported"
    )


def test_a_vanished_and_a_stalled_client_do_not_stop_the_others(stack: tuple[int, Path, BusConfig]) -> None:
    port, log_path, _ = stack
    joints = _full_key("sim/joint_states", None)

    async def session() -> None:
        async def subscribed_client() -> FoxgloveClient:
            client = await FoxgloveClient.connect(f"ws://127.0.0.1:{port}")
            await _until(client, lambda: client.channel_by_topic(joints) is not None, 60, "the joint states channel")
            channel = client.channel_by_topic(joints)
            assert channel is not None
            await client.subscribe(channel["id"])
            await _until(client, lambda: len(client.messages) >= 5, 30, "joint states")
            return client

        vanished, stalled, watcher = await subscribed_client(), await subscribed_client(), await subscribed_client()
        vanished.ws.transport.abort()  # no close handshake: the TCP connection just goes
        before = len(watcher.messages)  # the stalled client reads nothing from here on
        await _until(watcher, lambda: len(watcher.messages) >= before + 100, 60, "100 more joint states")
        await watcher.ws.close()
        stalled.ws.transport.abort()

    asyncio.run(session())
    time.sleep(1.0)
    log = log_path.read_text()
    assert "unsubscribed from surrogate/sim/joint_states (or left)" in log
    assert "Traceback" not in log
