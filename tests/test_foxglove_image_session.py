"""The bridge's image session on a real router: Zenoh's ingress downsampling passes each image
key at most at the configured rate (each key on its own), keeps the newest frames flowing, does
not touch other keys nor other subscribers of the same router, and keeps a config's own entries."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import pytest

from schemas.registry import topic
from services.bus import INGRESS_CAPS_ID, client_config, ingress_downsampling, open_bus
from services.config import BusConfig
from services.foxglove.image_session import image_rate_caps, open_image_bus

RGB, DEPTH, JOINTS = (
    topic(name).key("surrogate") for name in ("sim/camera/rgb", "sim/camera/depth", "sim/joint_states")
)


def test_the_entry_names_every_image_key_once_at_the_cap_on_ingress_puts() -> None:
    entry = ingress_downsampling(image_rate_caps([RGB, DEPTH, RGB], 30))
    assert entry == {
        "id": INGRESS_CAPS_ID,
        "flows": ["ingress"],
        "messages": ["put"],
        "rules": [{"key_expr": DEPTH, "freq": 30.0}, {"key_expr": RGB, "freq": 30.0}],
    }
    with pytest.raises(ValueError, match="> 0 Hz"):
        image_rate_caps([RGB], 0)
    with pytest.raises(ValueError, match="> 0 Hz"):
        BusConfig(ingress_rate_caps={RGB: 0.0})


def test_a_config_file_keeps_its_own_settings_and_downsampling_entries(tmp_path: Path) -> None:
    own = {"id": "site_rule", "flows": ["egress"], "messages": ["put"], "rules": [{"key_expr": "x/**", "freq": 1.0}]}
    base = tmp_path / "client.json5"
    base.write_text(json.dumps({"metadata": {"name": "foxglove-test"}, "downsampling": [own]}))
    conf = client_config(BusConfig(config_file=base, ingress_rate_caps={RGB: 12.5}))
    entries = json.loads(conf.get_json("downsampling"))
    assert [e["id"] for e in entries] == ["site_rule", INGRESS_CAPS_ID]
    assert entries[1]["rules"] == [{"key_expr": RGB, "freq": 12.5}]
    assert json.loads(conf.get_json("metadata")) == {"name": "foxglove-test"}
    without = client_config(BusConfig(config_file=base))  # no caps: the file's entries alone
    assert [e["id"] for e in json.loads(without.get_json("downsampling"))] == ["site_rule"]
    again = tmp_path / "written_back.json5"  # a config holding the bus's own entry: replaced, never doubled
    again.write_text(str(conf))
    twice = json.loads(
        client_config(BusConfig(config_file=again, ingress_rate_caps={DEPTH: 5.0})).get_json("downsampling")
    )
    assert [e["id"] for e in twice] == ["site_rule", INGRESS_CAPS_ID]
    assert twice[1]["rules"] == [{"key_expr": DEPTH, "freq": 5.0}]


def _count(bus, key: str, counts: dict[str, list[int]]):  # type: ignore[no-untyped-def]
    return bus.subscribe_raw(key.split("/", 1)[1], lambda k, payload: counts[k].append(int(payload)))


def test_images_arrive_at_most_at_the_cap_per_key_and_nothing_else_is_touched(router: BusConfig) -> None:
    rate_hz, publish_hz, seconds = 20.0, 200.0, 2.0
    bus = open_bus(router)
    with bus, open_bus(router) as plain:
        images = open_image_bus(bus, [RGB, DEPTH], rate_hz)
        try:
            capped: dict[str, list[int]] = {RGB: [], DEPTH: [], JOINTS: []}
            full: dict[str, list[int]] = {RGB: [], DEPTH: [], JOINTS: []}
            cancels = [_count(images, k, capped) for k in capped] + [_count(plain, k, full) for k in full]
            time.sleep(1.0)  # subscriptions reach the router
            stop = threading.Event()

            def publish() -> None:
                with open_bus(router) as sender:
                    i = 0
                    while not stop.is_set():
                        for key in (RGB, DEPTH, JOINTS):
                            sender.put_raw(key, str(i).encode())
                        i += 1
                        time.sleep(1.0 / publish_hz)

            thread = threading.Thread(target=publish)
            thread.start()
            time.sleep(seconds)
            stop.set()
            thread.join()
            time.sleep(0.5)
            for cancel in cancels:
                cancel()
        finally:
            images.close()
    sent = len(full[JOINTS])
    assert sent > 100, f"the publisher sent only {sent} samples in {seconds} s"
    assert len(full[RGB]) == len(full[DEPTH]) == sent, "another subscriber of the router lost frames"
    assert len(capped[JOINTS]) == sent, "a key outside the rules was downsampled"
    for key in (RGB, DEPTH):
        got = capped[key]
        assert 0.5 * rate_hz * seconds <= len(got) <= rate_hz * (seconds + 0.5) + 1, (key, len(got), sent)
        assert got == sorted(got), "frames out of order"
        assert got[-1] >= full[key][-1] - publish_hz / rate_hz * 2, "the newest frames stopped coming"
