"""The bridge's camera frames come through a Zenoh session of their own, downsampled at ingress.

A camera publishes up to 200 Hz of ~300 KB frames (the bus benchmark) while the bridge forwards
at most ``max_image_rate_hz`` of them per key: receiving the others only to drop them cost a
Python wake-up, a GIL hand-off and a copy of each frame (``payload.to_bytes()``) on the
bridge's transport thread, beside the control loop's messages on the same 2 cores. Zenoh's
``downsampling`` interceptor drops them in Zenoh's own receive path instead, before any Python
code runs: one rule per image key (each key keeps its own rate), ``ingress`` on this session
only, so no other subscriber of the router (vision, the recorder) loses a frame.

The session starts from the service's own Zenoh config (``--zenoh-config``, its credentials),
with the rules appended to any it already has; the merged config is handed over as a private
temporary file (mode 0600, removed as soon as the session is open) because a session is opened
from a config file (:class:`services.config.BusConfig`).
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Iterable
from pathlib import Path

import zenoh

from services.bus import ZenohBus, open_bus
from services.bus_api import BusError

RULE_ID = "surrogate_foxglove_images"
"""The ``id`` of the downsampling entry the bridge adds (a config may carry others)."""


def downsampling_entry(keys: Iterable[str], rate_hz: float) -> dict[str, object]:
    """Zenoh 1.x ``downsampling`` entry: every ``put`` received on one of ``keys`` (full keys,
    namespace included) passes at most ``rate_hz`` times a second, each key on its own."""
    if rate_hz <= 0:
        raise ValueError(f"an image rate cap must be > 0 Hz to downsample, got {rate_hz}")
    rules = [{"key_expr": key, "freq": float(rate_hz)} for key in sorted(set(keys))]
    if not rules:
        raise ValueError("no image keys to downsample")
    return {"id": RULE_ID, "flows": ["ingress"], "messages": ["put"], "rules": rules}


def downsampled_config(base: Path | None, keys: Iterable[str], rate_hz: float) -> zenoh.Config:
    """``base`` (or Zenoh's defaults) with the bridge's ingress downsampling appended."""
    try:
        conf = zenoh.Config.from_file(str(base)) if base is not None else zenoh.Config()
    except zenoh.ZError as exc:
        raise BusError(f"Zenoh config {base} is not valid: {exc}") from exc
    existing = [e for e in json.loads(conf.get_json("downsampling")) if e.get("id") != RULE_ID]
    conf.insert_json5("downsampling", json.dumps([*existing, downsampling_entry(keys, rate_hz)]))
    return conf


def open_image_bus(bus: ZenohBus, keys: Iterable[str], rate_hz: float) -> ZenohBus:
    """A second session like ``bus``'s (router, namespace, role, credentials) whose image keys
    arrive at most ``rate_hz`` per key. Close it when done (it is a context manager)."""
    conf = downsampled_config(bus.cfg.config_file, keys, rate_hz)
    fd, name = tempfile.mkstemp(prefix="surrogate-foxglove-", suffix=".json5")  # mode 0600
    path = Path(name)
    try:
        with os.fdopen(fd, "w") as file:
            file.write(str(conf))
        return open_bus(bus.cfg.model_copy(update={"config_file": path}))
    finally:
        path.unlink(missing_ok=True)
