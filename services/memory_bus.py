"""An in-memory bus with the Zenoh bus's interface, for unit tests of service loops.

Messages go through the same encode → bytes → decode path as on the wire, delivered
synchronously in the publishing thread; a message with a binary field travels in the binary
form (:mod:`services.binary_form`) to typed subscriptions and reaches raw ones in the standard JSON
form, as on Zenoh. Several :class:`MemoryBus` objects on one
:class:`MemoryNetwork` see each other, like sessions on one router. Never the only test of
something that crosses the wire: integration tests use the real router.
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Callable

from schemas.registry import DEFAULT_NAMESPACE, Topic
from services.binary_form import BinaryField, BinaryFormError, binary_encoding, standard_json
from services.bus_api import Bus, LivelinessCallback, SampleFeed
from services.key_match import key_matches


class MemoryNetwork:
    """What a router is to Zenoh sessions: delivers every put to every matching subscriber."""

    def __init__(self) -> None:
        self._lock = threading.RLock()
        self._subscribers: list[tuple[str, SampleFeed]] = []
        self._tokens: dict[str, int] = {}
        self._watchers: list[Callable[[str, bool], None]] = []
        self._services: dict[str, Callable[[bytes], bytes]] = {}
        self.log: list[tuple[str, bytes]] = []
        """Every put, in order, in the standard JSON form (for assertions)."""

    def put(self, key: str, payload: bytes, binary: BinaryField | None = None) -> None:
        standard = payload
        if binary is not None:
            with contextlib.suppress(BinaryFormError):  # a malformed sample (tests): logged as it was sent
                standard = standard_json(binary.data, payload, binary_encoding(binary.field))
        with self._lock:
            self.log.append((key, standard))
            targets = [cb for expr, cb in self._subscribers if key_matches(expr, key)]
        for callback in targets:
            callback(key, payload, binary)

    def attach(self, key_expr: str, callback: SampleFeed) -> Callable[[], None]:
        entry = (key_expr, callback)
        with self._lock:
            self._subscribers.append(entry)

        def cancel() -> None:
            with self._lock:
                if entry in self._subscribers:
                    self._subscribers.remove(entry)

        return cancel

    def set_token(self, key: str, alive: bool) -> None:
        with self._lock:
            count = self._tokens.get(key, 0) + (1 if alive else -1)
            if count <= 0:
                self._tokens.pop(key, None)
            else:
                self._tokens[key] = count
            watchers = list(self._watchers)
        for watcher in watchers:
            watcher(key, alive)

    def tokens(self) -> set[str]:
        with self._lock:
            return set(self._tokens)

    def watch(self, callback: Callable[[str, bool], None]) -> Callable[[], None]:
        with self._lock:
            self._watchers.append(callback)
            present = list(self._tokens)
        for key in present:
            callback(key, True)

        def cancel() -> None:
            with self._lock:
                if callback in self._watchers:
                    self._watchers.remove(callback)

        return cancel

    def serve(self, key: str, handler: Callable[[bytes], bytes]) -> Callable[[], None]:
        with self._lock:
            self._services[key] = handler
        return lambda: self._services.pop(key, None)  # type: ignore[func-returns-value, return-value]

    def request(self, key: str, payload: bytes) -> bytes:
        with self._lock:
            handler = self._services.get(key)
        if handler is None:
            raise TimeoutError(f"nobody answered {key}")
        return handler(payload)


class MemoryBus(Bus):
    """Delivers in the publishing thread unless ``threaded_delivery`` (then as the Zenoh bus does:
    one delivery thread, in arrival order)."""

    def __init__(
        self,
        network: MemoryNetwork | None = None,
        namespace: str = DEFAULT_NAMESPACE,
        role: str = "service",
        threaded_delivery: bool = False,
    ) -> None:
        super().__init__(namespace, role, threaded_delivery)
        self.network = network or MemoryNetwork()
        self._cancellers: list[Callable[[], None]] = []

    def put_raw(self, key: str, payload: bytes, topic: Topic | None = None) -> None:
        self.network.put(key, payload)

    def put_binary(self, key: str, payload: bytes, binary: BinaryField, topic: Topic | None = None) -> None:
        self.network.put(key, payload, binary)

    def _attach(self, key_expr: str, feed: SampleFeed, binary: bool = False) -> Callable[[], None]:
        cancel = self.network.attach(key_expr, feed)
        self._cancellers.append(cancel)
        return cancel

    def declare_token(self, key: str) -> Callable[[], None]:
        self.network.set_token(key, True)
        done = threading.Event()

        def undeclare() -> None:
            if not done.is_set():
                done.set()
                self.network.set_token(key, False)

        self._cancellers.append(undeclare)
        return undeclare

    def declare_alive(self, service: str) -> Callable[[], None]:
        return self.declare_token(self._health_key(service))

    def watch_tokens(self, key_expr: str, callback: Callable[[str, bool], None]) -> Callable[[], None]:
        def on_token(key: str, alive: bool) -> None:
            if key_matches(key_expr, key):
                callback(key, alive)

        cancel = self.network.watch(on_token)
        self._cancellers.append(cancel)
        return cancel

    def alive_services(self, timeout: float = 1.0) -> set[str]:
        prefix = self._health_key("x")[:-1]
        return {k[len(prefix) :] for k in self.network.tokens() if k.startswith(prefix)}

    def watch_liveliness(self, callback: LivelinessCallback) -> Callable[[], None]:
        prefix = self._health_key("x")[:-1]

        def on_token(key: str, alive: bool) -> None:
            if key.startswith(prefix):
                callback(key[len(prefix) :], alive)

        cancel = self.network.watch(on_token)
        self._cancellers.append(cancel)
        return cancel

    def serve(self, name: str, handler: Callable[[bytes], bytes]) -> Callable[[], None]:
        return self.network.serve(self._service_key(name), handler)

    def request(self, name: str, payload: bytes = b"", timeout: float = 5.0) -> bytes:
        return self.network.request(self._service_key(name), payload)

    def close(self) -> None:
        for cancel in reversed(self._cancellers):
            cancel()
        self._cancellers.clear()
        self._close_delivery()
