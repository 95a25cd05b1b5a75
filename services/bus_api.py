"""The bus interface every service uses; implemented by Zenoh (:mod:`services.bus`) and in memory
(:mod:`services.memory_bus`, for unit tests of service loops).

Services name topics by their registry name (``"cmd/joints/{group}"`` + ``param="head"``), never
by a spelled-out key; the bus adds the namespace.
"""

from __future__ import annotations

import abc
import logging
import threading
from collections import Counter
from collections.abc import Callable
from typing import TYPE_CHECKING

from schemas.base import Message
from schemas.registry import (
    DEFAULT_NAMESPACE,
    Topic,
    evaluation_only_keys,
    health_key,
    health_wildcard,
    service_key,
    split_namespace,
    topic,
)
from services.binary_form import BinaryField, BinaryFormError, binary_encoding, binary_field, standard_json
from services.delivery import Delivery
from services.key_match import key_matches
from services.publisher import Publisher
from services.subscription import RateLimitedLog, Received, Subscription

if TYPE_CHECKING:
    from services.clock import SimClock

log = logging.getLogger("surrogate.bus")

RawCallback = Callable[[str, bytes], None]
"""``(key, payload)`` for raw subscriptions (recorder, echo): the payload in the standard JSON
form, a sample in the binary form put back together (:func:`services.binary_form.standard_json`)."""
SplitRawCallback = Callable[[str, bytes, bytes | None, str], None]
"""``(key, payload, attachment, encoding)``: a sample as it travelled, for a consumer that splices
lazily (``standard_json(payload, attachment, encoding)`` when it needs the standard form)."""
SampleFeed = Callable[[str, bytes, BinaryField | None], None]
"""``(key, JSON, binary field)`` from a transport to the bus: the binary field ``None`` for a sample
in the standard form."""
LivelinessCallback = Callable[[str, bool], None]
"""``(service, alive)`` when a liveliness token appears or goes."""


ROLES = ("service", "evaluator", "user_standin")
EVALUATION_ROLES = ("evaluator", "user_standin")


class EvaluationOnlyError(PermissionError):
    """A subscription to a ground-truth key (``truth/*``, ``user/attention``) by a session that is
    neither an evaluator nor the user's stand-in."""


class Bus(abc.ABC):
    """A connection to the Surrogate bus in one namespace.

    ``role`` says what the session may read (``services.config.BusRole``): a ``service`` cannot
    subscribe to evaluation-only keys. Received samples reach subscriptions through one
    :class:`services.delivery.Delivery` per bus (a thread of its own when ``threaded_delivery``).
    """

    def __init__(
        self, namespace: str = DEFAULT_NAMESPACE, role: str = "service", threaded_delivery: bool = True
    ) -> None:
        if role not in ROLES:
            raise ValueError(f"unknown bus role {role!r}; choose one of {list(ROLES)}")
        self.namespace = namespace
        self.role = role
        self._subscriptions: list[Subscription[Message]] = []
        self._delivery = Delivery(f"delivery {namespace}", threaded=threaded_delivery)
        self._clock: SimClock | None = None
        self._clock_lock = threading.Lock()
        self._ready = False
        self._ready_callbacks: list[Callable[[], None]] = []
        self.raw_rejected: Counter[str] = Counter()
        """Samples per key a raw subscription could not put back into the standard form."""
        self._log_raw_rejected = RateLimitedLog(log, logging.WARNING)

    # -- readiness -------------------------------------------------------------------------------
    def ready(self) -> None:
        """Say that this session's service has created its subscriptions and publishers: what
        waits for that (the liveliness token of :func:`services.runtime.service_main`) happens now.
        Idempotent; :func:`services.ticks.ticks` calls it when its loop starts."""
        with self._clock_lock:
            if self._ready:
                return
            self._ready = True
            callbacks, self._ready_callbacks = self._ready_callbacks, []
        for callback in callbacks:
            callback()

    def when_ready(self, callback: Callable[[], None]) -> None:
        """Run ``callback`` once :meth:`ready` has been called (at once if it has)."""
        with self._clock_lock:
            if not self._ready:
                self._ready_callbacks.append(callback)
                return
        callback()

    @property
    def is_ready(self) -> bool:
        return self._ready

    def _check_may_read(self, what: str, keys: list[str]) -> None:
        if keys and self.role not in EVALUATION_ROLES:
            raise EvaluationOnlyError(
                f"{what} reads ground truth ({', '.join(keys[:3])}{', ...' if len(keys) > 3 else ''}), which is for "
                f"evaluation only; this session's role is {self.role!r}. Control, planning and vision must not "
                "read it: an experiment or tool opens its bus with role 'evaluator', the simulated user with "
                "'user_standin' (BusConfig.role, service_main(..., role=...))"
            )

    def sim_clock(self) -> SimClock:
        """The one :class:`services.clock.SimClock` of this bus (sim time from ``sim/clock``)."""
        with self._clock_lock:
            if self._clock is None:
                from services.clock import SimClock

                self._clock = SimClock(self)
            return self._clock

    # -- typed API -------------------------------------------------------------------------
    def publisher(self, name: str, param: str | None = None) -> Publisher[Message]:
        """Publisher for registry topic ``name`` (with its placeholder value ``param``)."""
        t = topic(name)
        return Publisher(self, t, t.key(self.namespace, param))

    def subscribe(
        self,
        name: str,
        param: str | None = None,
        *,
        callback: Callable[[Received[Message]], None] | None = None,
        depth: int | None = None,
    ) -> Subscription[Message]:
        """Subscribe to a registry topic. A topic with a placeholder and ``param=None`` matches
        every instance (``cmd/joints/*``); each :class:`Received` says which in ``param``."""
        t = topic(name)
        key_expr = t.wildcard(self.namespace) if (t.placeholder and param is None) else t.key(self.namespace, param)
        if t.evaluation_only:
            self._check_may_read(f"a subscription to {key_expr}", [key_expr])
        sub: Subscription[Message] = Subscription(key_expr, self.namespace, t.policy, depth, callback)
        delivery = self._delivery
        detach = self._attach(
            key_expr,
            lambda key, payload, binary: delivery.put(sub, key, payload, binary),
            binary=binary_field(t.model) is not None,
        )

        def close() -> None:
            detach()
            delivery.forget(sub)

        sub.set_closer(close)
        self._subscriptions.append(sub)
        return sub

    def counters(self) -> tuple[dict[str, int], dict[str, int]]:
        """(rejected, dropped) per key, over every subscription of this bus."""
        rejected: dict[str, int] = {}
        dropped: dict[str, int] = {}
        for sub in self._subscriptions:
            for k, v in sub.rejected.items():
                rejected[k] = rejected.get(k, 0) + v
            if sub.policy.value == "lossless":
                for k, v in sub.dropped.items():
                    dropped[k] = dropped.get(k, 0) + v
        return rejected, dropped

    # -- raw API (recorder, replay, echo) -----------------------------------------------------
    def subscribe_raw(self, key_expr: str, callback: RawCallback) -> Callable[[], None]:
        """Every sample under ``key_expr`` (``**`` is relative to the namespace), undecoded, in
        the standard JSON form. Returns a function that cancels the subscription. Refused for a
        ``service`` whose expression matches an evaluation-only key (the recorder is an
        evaluator). A sample in the binary form that cannot be put together is counted in
        :attr:`raw_rejected`, logged and skipped."""

        def split(key: str, payload: bytes, attachment: bytes | None, encoding: str) -> None:
            standard = self.standard_or_count(key, payload, attachment, encoding)
            if standard is not None:
                callback(key, standard)

        return self.subscribe_raw_split(key_expr, split)

    def subscribe_raw_split(self, key_expr: str, callback: SplitRawCallback) -> Callable[[], None]:
        """As :meth:`subscribe_raw`, the samples as they travelled: ``(key, payload, attachment,
        encoding)``, for a consumer that splices only what it passes on."""
        self.check_raw_expression(key_expr)

        def feed(key: str, payload: bytes, binary: BinaryField | None) -> None:
            if binary is None:
                callback(key, payload, None, "")
            else:  # as it travels: the bytes as the payload, the JSON as the attachment
                callback(key, binary.data, payload, binary_encoding(binary.field))

        return self._attach(f"{self.namespace}/{key_expr}", feed, binary=True)

    def standard_or_count(self, key: str, payload: bytes, attachment: bytes | None, encoding: str) -> bytes | None:
        """:func:`services.binary_form.standard_json`, or ``None`` (counted, logged) if it fails."""
        try:
            return standard_json(payload, attachment, encoding)
        except BinaryFormError as exc:
            self.raw_rejected[key] += 1
            self._log_raw_rejected(key, f"raw sample on {key} skipped: {exc.reason}", self.raw_rejected[key], exc.kind)
            return None

    def check_raw_expression(self, key_expr: str) -> None:
        """Raise :class:`EvaluationOnlyError` if this session may not read ``key_expr``."""
        full = f"{self.namespace}/{key_expr}"
        self._check_may_read(
            f"a raw subscription to {full}", [k for k in evaluation_only_keys(self.namespace) if key_matches(full, k)]
        )

    @abc.abstractmethod
    def put_raw(self, key: str, payload: bytes, topic: Topic | None = None) -> None:
        """Send bytes on a concrete, fully qualified key (no validation: replay, tests)."""

    @abc.abstractmethod
    def put_binary(self, key: str, payload: bytes, binary: BinaryField, topic: Topic | None = None) -> None:
        """Send a message in the binary form (:mod:`services.binary_form`) on a concrete key: the
        JSON of its other fields (``payload``) and its binary field."""

    @abc.abstractmethod
    def _attach(self, key_expr: str, feed: SampleFeed, binary: bool = False) -> Callable[[], None]:
        """Deliver every sample matching ``key_expr`` to ``feed``; return the canceller. ``binary``:
        the samples may come in the binary form (else the transport may skip looking)."""

    def relative(self, key: str) -> str | None:
        return split_namespace(key, self.namespace)

    # -- liveliness ------------------------------------------------------------------------
    @abc.abstractmethod
    def declare_token(self, key: str) -> Callable[[], None]:
        """Declare a liveliness token on a fully qualified key; returns its undeclarer."""

    @abc.abstractmethod
    def watch_tokens(self, key_expr: str, callback: Callable[[str, bool], None]) -> Callable[[], None]:
        """Call ``callback(key, alive)`` as tokens under ``key_expr`` come and go (present ones first)."""

    @abc.abstractmethod
    def declare_alive(self, service: str) -> Callable[[], None]:
        """Declare the liveliness token ``<ns>/health/<service>``; returns its undeclarer."""

    @abc.abstractmethod
    def alive_services(self, timeout: float = 1.0) -> set[str]:
        """Services whose liveliness token is present now."""

    @abc.abstractmethod
    def watch_liveliness(self, callback: LivelinessCallback) -> Callable[[], None]:
        """Call ``callback(service, alive)`` as tokens come and go (present ones first)."""

    # -- query / reply ----------------------------------------------------------------------
    @abc.abstractmethod
    def serve(self, name: str, handler: Callable[[bytes], bytes]) -> Callable[[], None]:
        """Answer requests on ``<ns>/srv/<name>`` with ``handler(request) -> reply``."""

    @abc.abstractmethod
    def request(self, name: str, payload: bytes = b"", timeout: float = 5.0) -> bytes:
        """Ask ``<ns>/srv/<name>``; raises ``TimeoutError`` if nobody answers in time."""

    @abc.abstractmethod
    def close(self) -> None:
        """Implementations end with :meth:`_close_delivery`."""

    def _close_delivery(self) -> None:
        if self._clock is not None:
            self._clock.close()
        self._delivery.close()

    def __enter__(self) -> Bus:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # helpers for implementations
    def _health_key(self, service: str) -> str:
        return health_key(service, self.namespace)

    def _health_wildcard(self) -> str:
        return health_wildcard(self.namespace)

    def _service_key(self, name: str) -> str:
        return service_key(name, self.namespace)

    def _service_of(self, key: str) -> str:
        return key.rsplit("/", 1)[-1]


class BusError(RuntimeError):
    """The bus could not be opened or used (router unreachable, bad endpoint)."""
