"""The Zenoh bus: the only module of Surrogate that imports ``zenoh``.

Sessions are clients of a router (``tcp/127.0.0.1:7447`` by default) with multicast scouting
off: the machine has no network beyond loopback, and two peers that only ``connect`` to a router
do not find each other. See ``docs/wire.md`` for the conventions.
"""

from __future__ import annotations

import json
import logging
import threading
import time
from collections.abc import Callable
from pathlib import Path

import zenoh

from schemas.registry import DEFAULT_NAMESPACE, QueuePolicy, Topic
from services.binary_form import BinaryField, binary_encoding, payload_field
from services.bus_api import Bus, BusError, LivelinessCallback, SampleFeed, SplitRawCallback
from services.config import BusConfig

log = logging.getLogger("surrogate.bus")

_PRIORITY = {
    QueuePolicy.LOSSLESS: zenoh.Priority.DATA_HIGH,
    QueuePolicy.LATEST: zenoh.Priority.DATA,
}
LARGE_PAYLOAD_BYTES = 64 * 1024
RAW_FIFO_CAPACITY = 8192
"""Samples a raw subscription's Rust-side FIFO holds before zenoh's receive thread waits."""


def publisher_qos(
    topic: Topic | None, lockstep: bool = False, block_latest: bool = False
) -> tuple[zenoh.CongestionControl, zenoh.Priority, bool]:
    """``(congestion control, priority, express)`` for a key of ``topic`` (``None``: raw, lossless).

    In real time, ``latest`` keys drop rather than block when a queue is full (a stalled subscriber
    must never slow the publisher: old state is worthless anyway) and ``lossless`` keys (commands,
    intents, EEG, acks) block; large payloads (images) go at a lower priority without express, so
    they never delay small state. ``sim/clock`` shares its lane with the joint states it follows:
    Zenoh keeps order only within one priority (measured: of 3,000 pairs sent DATA then BACKGROUND,
    the second overtook the first 2,780 times).

    In ``lockstep`` every key blocks and shares one priority lane, so each tick arrives after
    everything sent before it, whatever its key. ``block_latest`` (replay) makes ``latest`` keys
    block too, keeping their priorities."""
    if lockstep:
        return zenoh.CongestionControl.BLOCK, zenoh.Priority.DATA, True
    policy = topic.policy if topic is not None else QueuePolicy.LOSSLESS
    drop = policy is QueuePolicy.LATEST and not block_latest
    congestion = zenoh.CongestionControl.DROP if drop else zenoh.CongestionControl.BLOCK
    large = topic is not None and topic.max_payload_bytes > LARGE_PAYLOAD_BYTES * 16
    return congestion, zenoh.Priority.DATA_LOW if large else _PRIORITY[policy], not large


TX_QUEUE_BATCHES = 16
"""Batches each data priority's transmit queue holds per link (Zenoh's default is 2). An express
message takes a batch of its own, so with 2 a burst of a tick's messages (joint states, wrenches,
transforms, nine truth poses) filled the queue and ``latest`` samples were dropped at the sender;
16 x 64 KB per priority absorbs a tick's burst (4 MB per link in all)."""


def _queue_settings(conf: zenoh.Config) -> None:
    for priority in ("data_high", "data", "data_low", "background"):
        conf.insert_json5(f"transport/link/tx/queue/size/{priority}", str(TX_QUEUE_BATCHES))


INGRESS_CAPS_ID = "surrogate_ingress_caps"
"""The ``id`` of the ``downsampling`` entry :attr:`BusConfig.ingress_rate_caps` adds (a config
file may carry entries of its own, which are kept)."""


def ingress_downsampling(caps: dict[str, float]) -> dict[str, object]:
    """Zenoh 1.x ``downsampling`` entry: every ``put`` received on a key of ``caps`` (full keys,
    namespace included) passes at most its rate [Hz], each key on its own."""
    rules = [{"key_expr": key, "freq": float(caps[key])} for key in sorted(caps)]
    return {"id": INGRESS_CAPS_ID, "flows": ["ingress"], "messages": ["put"], "rules": rules}


def client_config(cfg: BusConfig) -> zenoh.Config:
    """The Zenoh config a session of ``cfg`` opens with: its config file (or Zenoh's defaults)
    with the bus's settings on top."""
    try:
        conf = zenoh.Config.from_file(str(cfg.config_file)) if cfg.config_file else zenoh.Config()
    except zenoh.ZError as exc:
        raise BusError(f"Zenoh config {cfg.config_file} is not valid: {exc}") from exc
    if cfg.ingress_rate_caps:
        own = [e for e in json.loads(conf.get_json("downsampling")) if e.get("id") != INGRESS_CAPS_ID]
        conf.insert_json5("downsampling", json.dumps([*own, ingress_downsampling(cfg.ingress_rate_caps)]))
    conf.insert_json5("mode", json.dumps(cfg.mode))
    if cfg.connect:
        conf.insert_json5("connect/endpoints", json.dumps(list(cfg.connect)))
    if cfg.listen:
        conf.insert_json5("listen/endpoints", json.dumps(list(cfg.listen)))
    conf.insert_json5("scouting/multicast/enabled", "false")
    _queue_settings(conf)
    return conf


class ZenohBus(Bus):
    """A Zenoh session speaking the Surrogate contract."""

    def __init__(self, cfg: BusConfig) -> None:
        super().__init__(cfg.namespace, cfg.role)
        self.cfg = cfg
        # in lockstep every publish blocks: a callback that publishes must not do so on the receive
        # thread, which would then stop reading what the router sends (services/delivery.py)
        self._delivery.inline_callbacks = not cfg.lockstep
        conf = client_config(cfg)
        try:
            self.session = zenoh.open(conf)
        except zenoh.ZError as exc:
            hint = " (is a router running? start one with `surrogate router`)" if cfg.mode == "client" else ""
            raise BusError(f"could not open a Zenoh session ({cfg.describe()}): {exc}{hint}") from exc
        self._publishers: dict[str, zenoh.Publisher] = {}
        self._encodings: dict[str, zenoh.Encoding] = {}
        self._raw_cancellers: list[Callable[[], None]] = []
        self._lock = threading.Lock()
        self._closed = False
        if cfg.mode == "client" and cfg.wait_for_router_s > 0:
            self._wait_for_router(cfg.wait_for_router_s)

    def _wait_for_router(self, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if list(self.session.info.routers_zid()):
                return
            time.sleep(0.05)
        self.session.close()
        raise BusError(
            f"no Zenoh router reachable at {list(self.cfg.connect)} within {timeout_s:.1f} s; "
            "start one with `surrogate router` or `surrogate up compose/<stack>.yaml`"
        )

    # -- data ------------------------------------------------------------------------------
    def _zenoh_publisher(self, key: str, topic: Topic | None) -> zenoh.Publisher:
        pub = self._publishers.get(key)
        if pub is None:
            with self._lock:
                pub = self._publishers.get(key)
                if pub is None:
                    congestion, priority, express = publisher_qos(topic, self.cfg.lockstep, self.cfg.block_latest)
                    pub = self.session.declare_publisher(
                        key, congestion_control=congestion, priority=priority, express=express
                    )
                    self._publishers[key] = pub
        return pub

    def put_raw(self, key: str, payload: bytes, topic: Topic | None = None) -> None:
        self._zenoh_publisher(key, topic).put(payload)

    def put_binary(self, key: str, payload: bytes, binary: BinaryField, topic: Topic | None = None) -> None:
        """The bytes as the Zenoh payload and the JSON as the attachment (not the other way round:
        a 230 KB attachment arrived ~160 µs later than the same bytes as the payload)."""
        encoding = self._encodings.get(binary.field)
        if encoding is None:
            encoding = self._encodings[binary.field] = zenoh.Encoding(binary_encoding(binary.field))
        self._zenoh_publisher(key, topic).put(binary.data, encoding=encoding, attachment=payload)

    def subscribe_raw_split(self, key_expr: str, callback: SplitRawCallback) -> Callable[[], None]:
        """Every sample under ``key_expr``, undecoded, delivered in order on a dedicated thread,
        as ``(key, payload, attachment, encoding)``; :meth:`subscribe_raw` puts a sample in the
        binary form back together there, never on Zenoh's receive thread.

        Raw subscriptions carry everything (the recorder subscribes to ``**``), so they are fed
        through a Rust FIFO that a Python thread drains: zenoh's receive thread then never waits
        for the GIL, which with a direct callback capped the recorder at ~19k samples/s. The
        returned canceller stops delivery; samples already received are delivered before it
        returns."""
        self.check_raw_expression(key_expr)
        full_expr = f"{self.namespace}/{key_expr}"
        sub = self.session.declare_subscriber(full_expr, zenoh.handlers.FifoChannel(RAW_FIFO_CAPACITY))
        fifo = sub.handler  # still yields what it holds after the subscriber is undeclared

        def drain() -> None:
            while True:
                try:
                    sample = fifo.recv()
                except zenoh.ZError:  # undeclared and empty
                    return
                try:
                    encoding = str(sample.encoding)
                    attachment = sample.attachment if payload_field(encoding) is not None else None
                    data = attachment.to_bytes() if attachment is not None else None
                    callback(str(sample.key_expr), sample.payload.to_bytes(), data, encoding)
                except Exception:  # a consumer bug must not stop the subscription
                    log.exception("raw subscriber of %s failed on a sample from %s", full_expr, sample.key_expr)

        thread = threading.Thread(target=drain, name=f"raw {full_expr}", daemon=True)
        thread.start()
        cancelled = threading.Event()

        def cancel() -> None:
            if cancelled.is_set():
                return
            cancelled.set()
            sub.undeclare()
            if threading.current_thread() is not thread:
                thread.join(timeout=5.0)

        self._raw_cancellers.append(cancel)
        return cancel

    def _attach(self, key_expr: str, feed: SampleFeed, binary: bool = False) -> Callable[[], None]:
        """``feed`` runs on Zenoh's receive task itself (``indirect=False``): it only appends to the
        delivery inbox, and running it there keeps the arrival order across subscriptions, which
        zenoh-python's default (each callback subscriber on a thread of its own) loses (measured:
        a key's sample published after another key's arrived before it in half the cases). Only a
        ``binary`` subscription reads the encoding (~1.5 µs a sample) for the binary form."""

        def on_sample(sample: zenoh.Sample) -> None:
            feed(str(sample.key_expr), sample.payload.to_bytes(), None)

        def on_binary_sample(sample: zenoh.Sample) -> None:
            field = payload_field(str(sample.encoding))
            if field is None:
                feed(str(sample.key_expr), sample.payload.to_bytes(), None)
                return
            attachment = sample.attachment  # the JSON; b"" without one: rejected when decoded
            json_part = attachment.to_bytes() if attachment is not None else b""
            feed(str(sample.key_expr), json_part, BinaryField(field, sample.payload.to_bytes()))

        handler = zenoh.handlers.Callback(on_binary_sample if binary else on_sample, indirect=False)
        sub = self.session.declare_subscriber(key_expr, handler)
        return sub.undeclare

    # -- liveliness ------------------------------------------------------------------------
    def declare_token(self, key: str) -> Callable[[], None]:
        token = self.session.liveliness().declare_token(key)
        return token.undeclare

    def watch_tokens(self, key_expr: str, callback: Callable[[str, bool], None]) -> Callable[[], None]:
        def on_sample(sample: zenoh.Sample) -> None:
            callback(str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT)

        sub = self.session.liveliness().declare_subscriber(key_expr, on_sample, history=True)
        return sub.undeclare

    def declare_alive(self, service: str) -> Callable[[], None]:
        return self.declare_token(self._health_key(service))

    def alive_services(self, timeout: float = 1.0) -> set[str]:
        replies = self.session.liveliness().get(self._health_wildcard(), timeout=timeout)
        names = set()
        for reply in replies:
            if reply.ok is not None:
                names.add(self._service_of(str(reply.ok.key_expr)))
        return names

    def watch_liveliness(self, callback: LivelinessCallback) -> Callable[[], None]:
        return self.watch_tokens(self._health_wildcard(), lambda key, alive: callback(self._service_of(key), alive))

    # -- query / reply ---------------------------------------------------------------------
    def serve(self, name: str, handler: Callable[[bytes], bytes]) -> Callable[[], None]:
        key = self._service_key(name)

        def on_query(query: zenoh.Query) -> None:
            request = query.payload.to_bytes() if query.payload is not None else b""
            try:
                query.reply(key, handler(request))
            except Exception as exc:  # reply with the error rather than leaving the caller hanging
                log.exception("handler for %s failed", key)
                query.reply_err(f"{type(exc).__name__}: {exc}")

        queryable = self.session.declare_queryable(key, on_query)
        return queryable.undeclare

    def request(self, name: str, payload: bytes = b"", timeout: float = 5.0) -> bytes:
        key = self._service_key(name)
        for reply in self.session.get(key, payload=payload, timeout=timeout):
            if reply.ok is not None:
                return bytes(reply.ok.payload.to_bytes())
            error = reply.err.payload.to_string() if reply.err is not None else "unknown error"
            raise RuntimeError(f"{key} answered with an error: {error}")
        raise TimeoutError(f"nobody answered {key} within {timeout} s")

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        for sub in self._subscriptions:
            sub.close()
        for cancel in self._raw_cancellers:
            cancel()
        for pub in self._publishers.values():
            pub.undeclare()
        self.session.close()
        self._close_delivery()


def open_bus(cfg: BusConfig | None = None) -> ZenohBus:
    """Open a client session to the router described by ``cfg`` (defaults: loopback router)."""
    return ZenohBus(cfg or BusConfig())


def start_zenoh_log(directive: str) -> None:
    """Send Zenoh's own (Rust) log to stderr with ``directive`` (``RUST_LOG`` wins when set)."""
    zenoh.init_log_from_env_or(directive)


def run_router(listen: list[str], config_file: Path | None, stop: threading.Event) -> None:
    """Run a Zenoh router in this process until ``stop`` is set."""
    try:
        conf = zenoh.Config.from_file(str(config_file)) if config_file else zenoh.Config()
    except zenoh.ZError as exc:
        raise BusError(f"router config {config_file} is not valid: {exc}") from exc
    conf.insert_json5("mode", '"router"')
    _queue_settings(conf)
    if listen:
        conf.insert_json5("listen/endpoints", json.dumps(listen))
    conf.insert_json5("scouting/multicast/enabled", "false")
    try:
        session = zenoh.open(conf)
    except zenoh.ZError as exc:
        raise BusError(f"could not start the Zenoh router listening on {listen}: {exc}") from exc
    log.info("router %s listening on %s", session.zid(), listen)
    try:
        stop.wait()
    finally:
        session.close()


class BareZenoh:
    """Plain zenoh-python with nothing of Surrogate's on top (no namespace, no validation, no
    queues): the reference that ``benchmarks/bus_latency.py`` measures the bus against.

    The same client settings as :class:`ZenohBus`; payloads are bytes both ways and callbacks
    run on zenoh's receive thread.
    """

    def __init__(self, cfg: BusConfig) -> None:
        try:
            self.session = zenoh.open(client_config(cfg))
        except zenoh.ZError as exc:
            raise BusError(f"could not open a Zenoh session ({cfg.describe()}): {exc}") from exc
        self._entities: list[zenoh.Subscriber | zenoh.Publisher] = []

    def publisher(self, key: str, express: bool = False) -> Callable[[bytes], None]:
        """A ``put(payload)`` function for ``key``."""
        pub = self.session.declare_publisher(key, express=express)
        self._entities.append(pub)
        return pub.put

    def subscribe(self, key_expr: str, callback: Callable[[bytes], None]) -> Callable[[], None]:
        """Call ``callback(payload)`` for every sample; returns the canceller."""
        sub = self.session.declare_subscriber(key_expr, lambda sample: callback(sample.payload.to_bytes()))
        self._entities.append(sub)
        return sub.undeclare

    def close(self) -> None:
        self.session.close()


__all__ = [
    "DEFAULT_NAMESPACE",
    "BareZenoh",
    "BusConfig",
    "BusError",
    "ZenohBus",
    "open_bus",
    "run_router",
    "start_zenoh_log",
]
