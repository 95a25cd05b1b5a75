"""The bridge's camera frames come through a Zenoh session of their own, downsampled at ingress.

A camera publishes up to 200 Hz of ~300 KB frames (the bus benchmark) while the bridge forwards
at most ``max_image_rate_hz`` of them per key: receiving the others only to drop them cost a
Python wake-up, a GIL hand-off and a copy of each frame (``payload.to_bytes()``) on the
bridge's transport thread, beside the control loop's messages on the same 2 cores. Zenoh's
``downsampling`` interceptor drops them in Zenoh's own receive path instead, before any Python
code runs: one cap per image key (each key keeps its own rate), on this session's ingress only,
so no other subscriber of the router (vision, the recorder) loses a frame. The session starts
from the service's own settings (router, namespace, role, ``--zenoh-config`` and its
credentials); :attr:`services.config.BusConfig.ingress_rate_caps` adds the caps.
"""

from __future__ import annotations

from collections.abc import Iterable

from services.bus import ZenohBus, open_bus


def image_rate_caps(keys: Iterable[str], rate_hz: float) -> dict[str, float]:
    """Every key of ``keys`` (full keys, namespace included) capped at ``rate_hz``."""
    if rate_hz <= 0:
        raise ValueError(f"an image rate cap must be > 0 Hz to downsample, got {rate_hz}")
    caps = dict.fromkeys(sorted(set(keys)), float(rate_hz))
    if not caps:
        raise ValueError("no image keys to downsample")
    return caps


def open_image_bus(bus: ZenohBus, keys: Iterable[str], rate_hz: float) -> ZenohBus:
    """A second session like ``bus``'s whose image keys arrive at most ``rate_hz`` per key.
    Close it when done (it is a context manager)."""
    return open_bus(bus.cfg.model_copy(update={"ingress_rate_caps": image_rate_caps(keys, rate_hz)}))
