"""The bus → Foxglove WebSocket bridge: advertise every key as it appears, forward what is watched.

Threads and what each may cost:

- the bus's transport thread runs :meth:`Bridge.on_sample` for every registry topic (one
  subscription each; keys outside the registry are not seen): it advertises a new key (once) and,
  only if some client subscribed to that key, appends the raw bytes to the key's slot
  (:class:`services.foxglove.latest.LatestSlots`); nothing else, so the bridge never delays the
  bus nor any other subscriber. Image keys (a payload bound above the default) are advertised
  when their publisher's liveliness token appears, received only while a client watches them,
  on a session of their own that Zenoh downsamples at ingress to ``max_image_rate_hz`` per key
  (:mod:`services.foxglove.image_session`: the frames above the cap never reach Python);
- the forwarding thread (:meth:`Bridge.forward`) wakes when a sample is stored, waits
  ``forward_delay_ms`` (the bus's other subscribers handle the same sample at that moment: the
  viewer's work comes after theirs, not beside it, and what arrives meanwhile goes in one batch),
  then reads each sample's sim-time stamp (validating small messages), hands it to the SDK
  (``Channel.log``: a non-blocking copy into each subscribed client's queue) and broadcasts the
  sim time;
- the SDK's own runtime writes to each client; a client that stops reading has its queue
  bounded by ``message_backlog_size`` (the SDK drops the oldest data message when it is full), so
  it keeps the newest messages and never holds up another client.

All of them run niced (``--nice``, :func:`services.foxglove.main.lower_priority`): a viewer.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import Counter
from collections.abc import Callable

import foxglove
from foxglove.websocket import Capability, ChannelView, Client, ServerListener

from schemas.registry import TOPICS
from services.bus_api import Bus
from services.foxglove.assets import PackageFiles
from services.foxglove.channels import DEFAULT_MAX_PAYLOAD, VALIDATE_MAX_BYTES, ChannelBook, PayloadError, stamp_ns
from services.foxglove.config import FoxgloveConfig
from services.foxglove.latest import LatestSlots

TIME_PERIOD_S = 0.1
"""How often the server's time (the newest sim-time stamp forwarded) is broadcast [s]."""
log = logging.getLogger("surrogate.foxglove")


class Bridge(ServerListener):
    """A running Foxglove WebSocket server fed from ``bus`` (which must read ``truth/**``: role
    ``evaluator``, as the recorder). Also the SDK's server listener."""

    def __init__(self, bus: Bus, cfg: FoxgloveConfig) -> None:
        self.bus, self.cfg = bus, cfg
        self.book = ChannelBook(bus.namespace, cfg.depth)
        self.slots = LatestSlots(self._depth_of)
        self.files = PackageFiles(cfg.robot)
        self._watchers: Counter[str] = Counter()
        self._clients: dict[int, set[str]] = {}
        self._lock = threading.Lock()
        self.invalid_logged: Counter[str] = Counter()
        self.newest_stamp_ns = 0
        self._image_period_s = 1.0 / cfg.max_image_rate_hz if cfg.max_image_rate_hz > 0 else 0.0
        self._settle_s = cfg.forward_delay_ms * 1e-3
        self.server = self._start(cfg.port)
        self.port = self.server.port
        ns = bus.namespace
        on_demand = [t for t in TOPICS if t.max_payload_bytes > DEFAULT_MAX_PAYLOAD and not t.placeholder]
        self._on_demand = {t.key(ns): t for t in on_demand}
        """Image keys: advertised when their publisher's liveliness token appears, received from
        the bus only while a client watches them (no copy of a camera frame for nobody)."""
        self._demand_subs: dict[str, Callable[[], None]] = {}
        self._image_bus, self.images_downsampled = self._open_image_bus()
        self._cancels = [bus.subscribe_raw(t.name_glob, self.on_sample) for t in TOPICS if t not in on_demand]
        self._cancels.append(bus.watch_liveliness(self._on_service))

    def _open_image_bus(self) -> tuple[Bus, bool]:
        """The session image keys are received on, and whether Zenoh downsamples them there to
        ``max_image_rate_hz`` (:mod:`services.foxglove.image_session`): on a Zenoh bus with a cap,
        a session of its own; otherwise the bus itself, the cap then applied in :meth:`on_sample`."""
        from services.bus import ZenohBus

        if not isinstance(self.bus, ZenohBus) or not self._image_period_s or not self._on_demand:
            return self.bus, False
        from services.foxglove.image_session import open_image_bus

        images = open_image_bus(self.bus, self._on_demand, self.cfg.max_image_rate_hz)
        log.info("images arrive downsampled by Zenoh to %g Hz per key", self.cfg.max_image_rate_hz)
        return images, True

    def _start(self, port: int) -> foxglove.WebSocketServer:
        """The server on ``port``; on a free one (said in the log) if that one is taken, so a
        stack is not stopped by a busy viewer port."""
        try:
            return foxglove.start_server(
                name=f"surrogate {self.bus.namespace}",
                host=self.cfg.host,
                port=port,
                capabilities=[Capability.Time],
                server_listener=self,
                asset_handler=self.files.fetch_asset,
                message_backlog_size=self.cfg.backlog,
            )
        except RuntimeError as exc:
            if port == 0:
                raise
            log.warning("cannot listen on %s:%d (%s); using a free port instead", self.cfg.host, port, exc)
            return self._start(0)

    # -- the bus's thread --------------------------------------------------------------------
    def on_sample(self, key: str, payload: bytes) -> None:
        entry = self.book.get(key)
        if entry is None or self._watchers[key] == 0:
            return
        if entry.depth == 1 and self._image_period_s and not self.images_downsampled:  # at most the cap per key
            now = time.monotonic()
            if now < entry.next_due_s:
                entry.rate_dropped += 1
                return
            entry.next_due_s = now + self._image_period_s
        self.slots.put(key, payload)

    def _depth_of(self, key: str) -> int:
        entry = self.book.known(key)
        return entry.depth if entry is not None else 1

    def _on_service(self, service: str, alive: bool) -> None:
        if alive:
            for key, t in self._on_demand.items():
                if t.publisher == service:
                    self.book.get(key)

    def _demand(self, key: str, wanted: bool) -> None:
        """Receive an on-demand key from the bus while someone watches it."""
        t = self._on_demand.get(key)
        if t is None:
            return
        with self._lock:
            cancel = self._demand_subs.pop(key, None)
            if wanted:
                self._demand_subs[key] = cancel or self._image_bus.subscribe_raw(t.name_glob, self.on_sample)
                return
        if cancel is not None:
            cancel()

    # -- the SDK's listener callbacks ---------------------------------------------------------
    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        entry = self.book.by_id(channel.id)
        if entry is None:
            return
        with self._lock:
            self._watchers[entry.key] += 1
            self._clients.setdefault(client.id, set()).add(entry.key)
        self._demand(entry.key, wanted=True)
        log.info("client %d subscribed to %s", client.id, entry.key)

    def on_unsubscribe(self, client: Client, channel: ChannelView) -> None:
        """Also called for each of a client's channels when it disconnects, cleanly or not."""
        entry = self.book.by_id(channel.id)
        if entry is None:
            return
        with self._lock:
            self._watchers[entry.key] = max(0, self._watchers[entry.key] - 1)
            keys = self._clients.get(client.id, set())
            keys.discard(entry.key)
            if not keys:
                self._clients.pop(client.id, None)
            nobody = self._watchers[entry.key] == 0
        if nobody:
            self._demand(entry.key, wanted=False)
            self.slots.forget(entry.key)
        log.info(
            "client %d unsubscribed from %s (or left)%s",
            client.id,
            entry.key,
            "; nobody watches it now" if nobody else "",
        )

    def watched(self) -> dict[str, int]:
        with self._lock:
            return {k: n for k, n in self._watchers.items() if n > 0}

    # -- the forwarding thread ----------------------------------------------------------------
    def forward(self, stop: threading.Event) -> None:
        """Hand stored samples to the server until ``stop`` is set."""
        last_time_s = 0.0
        while not stop.is_set():
            for sample in self.slots.take(timeout_s=TIME_PERIOD_S, settle_s=self._settle_s):
                entry = self.book.known(sample.key)
                if entry is None or self._watchers[sample.key] == 0:
                    continue
                try:
                    validate = len(sample.payload) <= VALIDATE_MAX_BYTES
                    stamp = stamp_ns(sample.key, sample.payload, validate, self.bus.namespace)
                except PayloadError as exc:
                    entry.invalid += 1
                    self._log_invalid(exc)
                    continue
                entry.channel.log(sample.payload, log_time=stamp)
                entry.forwarded += 1
                self.newest_stamp_ns = max(self.newest_stamp_ns, stamp)
            now = time.monotonic()
            if self.newest_stamp_ns and now - last_time_s >= TIME_PERIOD_S:
                self.server.broadcast_time(self.newest_stamp_ns)
                last_time_s = now

    def _log_invalid(self, exc: PayloadError) -> None:
        self.invalid_logged[exc.key] += 1
        n = self.invalid_logged[exc.key]
        if n in (1, 10, 100) or n % 1000 == 0:
            log.warning("not forwarded (%d on this key): %s", n, exc)

    def summary(self) -> str:
        entries = self.book.entries()
        forwarded = sum(e.forwarded for e in entries)
        invalid = sum(e.invalid for e in entries)
        dropped = sum(self.slots.dropped.values())
        capped = sum(e.rate_dropped for e in entries)
        return (
            f"{len(entries)} channels advertised, {forwarded} messages forwarded, {invalid} invalid, "
            f"{dropped} replaced by newer ones before forwarding, {capped} images above the rate cap"
        )

    def close(self) -> None:
        with self._lock:
            cancels = [*self._cancels, *self._demand_subs.values()]
            self._demand_subs.clear()
        for cancel in cancels:
            cancel()
        if self._image_bus is not self.bus:
            self._image_bus.close()
        self.server.stop()
        self.book.close()
