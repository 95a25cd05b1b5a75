"""A service stops by itself when it is orphaned: its supervisor is gone (the pipe the supervisor
holds open reads EOF) or its router is gone for good (absent for ``grace_s`` without a break).

On Linux, ``surrogate up`` also starts every service under
:mod:`services.supervisor.orphan_guard` (SIGTERM when the supervisor dies); the pipe works on
every POSIX system and is what a service's own watchdog thread reads. A service wires both with
one call, from the thread that runs it::

    stop_watching = watch_orphaning(stop.set, bus.cfg.connect)

Pure of zenoh: the router probe is a TCP connect to the router's endpoint, or any callable.
"""

from __future__ import annotations

import logging
import os
import re
import socket
import threading
import time
from collections.abc import Callable, Sequence

SUPERVISOR_FD_ENV = "SURROGATE_SUPERVISOR_FD"
"""Environment variable holding the read end of the supervisor's pipe, as a file descriptor
(``services.supervisor.orphan_guard``, which imports only the standard library, repeats it)."""
ROUTER_GRACE_S = 10.0
"""How long the router may be unreachable before a service stops [s]. A router restarted by
``surrogate up`` is back in ~0.3 s and Zenoh clients reconnect within ~1 s (docs/deployment.md);
10 s also covers a restart after the longest stack back-off (5 s) and a short network outage."""
ROUTER_PROBE_PERIOD_S = 1.0
"""How often the router is probed [s]."""
_ENDPOINT = re.compile(r"^(?:tcp|tls)/(?:\[(?P<ip6>[^\]]+)\]|(?P<host>[^:/\[\]]+)):(?P<port>\d+)(?:#.*)?$")
log = logging.getLogger("surrogate.orphan")


class RouterAbsence:
    """Decides when an absent router is gone for good: unreachable at every probe for at least
    ``grace_s`` seconds in a row. Feed it probes with :meth:`update`."""

    def __init__(self, grace_s: float = ROUTER_GRACE_S) -> None:
        if grace_s <= 0:
            raise ValueError(f"grace_s must be > 0 s, got {grace_s}")
        self.grace_s = grace_s
        self._absent_since_s: float | None = None

    def update(self, reachable: bool, now_s: float) -> bool:
        """Record one probe at monotonic time ``now_s`` [s]; ``True`` once the router is gone for good."""
        if reachable:
            self._absent_since_s = None
            return False
        if self._absent_since_s is None:
            self._absent_since_s = now_s
        return now_s - self._absent_since_s >= self.grace_s


def tcp_probe(endpoints: Sequence[str], timeout_s: float = 0.5) -> Callable[[], bool]:
    """A probe that is true when a TCP connection to any of ``endpoints`` (``tcp/`` or ``tls/``
    ``HOST:PORT``) succeeds. Other locators (``udp/``, ``unixsock-stream/``) cannot be probed so:
    with one of those present the probe always says reachable (the router watch is then off)."""
    addresses: list[tuple[str, int]] = []
    for endpoint in endpoints:
        match = _ENDPOINT.match(endpoint.strip())
        if match is None:
            return lambda: True
        host = match.group("ip6") or match.group("host")
        host = {"0.0.0.0": "127.0.0.1", "::": "::1"}.get(host, host)
        addresses.append((host, int(match.group("port"))))

    def probe() -> bool:
        for address in addresses:
            try:
                with socket.create_connection(address, timeout=timeout_s):
                    return True
            except OSError:
                continue
        return False

    return probe


def _watch_pipe(fd: int, on_orphaned: Callable[[str], None], stopped: threading.Event) -> None:
    try:
        while not stopped.is_set():
            if os.read(fd, 1) == b"":  # EOF: every write end is closed, the supervisor is gone
                if not stopped.is_set():
                    on_orphaned("the supervisor that started this service is gone (its pipe reads EOF)")
                return
    except OSError as exc:
        log.warning("cannot watch the supervisor's pipe (fd %d): %s", fd, exc)


def _watch_router(
    probe: Callable[[], bool],
    absence: RouterAbsence,
    period_s: float,
    on_orphaned: Callable[[str], None],
    stopped: threading.Event,
) -> None:
    while not stopped.wait(period_s):
        if absence.update(probe(), time.monotonic()):
            on_orphaned(f"the router has been unreachable for {absence.grace_s:g} s (gone for good)")
            return


def watch_orphaning(
    on_orphaned: Callable[[], None],
    router_endpoints: Sequence[str] = (),
    *,
    grace_s: float = ROUTER_GRACE_S,
    period_s: float = ROUTER_PROBE_PERIOD_S,
    probe: Callable[[], bool] | None = None,
    supervisor_fd: int | None = None,
) -> Callable[[], None]:
    """Call ``on_orphaned()`` once (then stop watching) when the supervisor's pipe reads EOF or
    the router stays unreachable for ``grace_s`` seconds. ``supervisor_fd`` defaults to
    ``$SURROGATE_SUPERVISOR_FD`` (not set: no supervisor to watch); ``probe`` defaults to
    :func:`tcp_probe` of ``router_endpoints`` (empty: no router watch). Returns a function that
    stops watching (the threads are daemons and hold nothing)."""
    stopped = threading.Event()
    fired = threading.Lock()

    def orphaned(reason: str) -> None:
        if fired.acquire(blocking=False):
            log.warning("stopping: %s", reason)
            stopped.set()
            on_orphaned()

    if supervisor_fd is None and os.environ.get(SUPERVISOR_FD_ENV, "").isdigit():
        supervisor_fd = int(os.environ[SUPERVISOR_FD_ENV])
    if supervisor_fd is not None:
        threading.Thread(
            target=_watch_pipe, args=(supervisor_fd, orphaned, stopped), name="supervisor-watch", daemon=True
        ).start()
    if probe is None and router_endpoints:
        probe = tcp_probe(router_endpoints)
    if probe is not None:
        threading.Thread(
            target=_watch_router,
            args=(probe, RouterAbsence(grace_s), period_s, orphaned, stopped),
            name="router-watch",
            daemon=True,
        ).start()
    return stopped.set
