"""Which service may publish on which key, read from the registry's publisher column.

Pure: no zenoh. The registry names one publisher per topic (``Topic.publisher``), or one per
instance of a placeholder (``Topic.owner(param)``); a few rows name every service (``*``) or
something that is not a running service (demonstration files, played by ``surrogate replay``).
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass

from schemas.registry import DEFAULT_NAMESPACE, HEARTBEAT_TOPIC, TOPICS, Topic, check_namespace
from services.key_match import key_matches

EVERY_SERVICE = "*"
PUBLISHER_ALIASES: dict[str, str] = {"motion demonstration files": "replay"}
"""Publisher-column entries that are not a service name, and the service that publishes them."""
EXTRA_SERVICES: tuple[str, ...] = ("recorder", "supervisor", "introspect", "experiment")
"""Services that publish only their own heartbeat (and lockstep acks) but still need credentials:
the recorder, ``surrogate up``, ``surrogate topics/echo/probe`` and experiment runners."""
_SERVICE = re.compile(r"^[a-z0-9_]+$")


class AclError(ValueError):
    """A registry row or a request that the access-control generator cannot turn into rules."""


@dataclass(frozen=True)
class Grant:
    """``service`` may publish (put and delete) on ``key_expr`` (a concrete key or a ``*`` glob)."""

    service: str
    key_expr: str
    topic: str


def _service_name(entry: str, topic_name: str) -> str:
    name = PUBLISHER_ALIASES.get(entry, entry)
    if not _SERVICE.match(name):
        raise AclError(
            f"topic {topic_name!r}: publisher {entry!r} is not a service name (lower-case letters, digits, _); "
            f"give it an owner per instance (Topic.owners) or an alias in PUBLISHER_ALIASES"
        )
    return name


def topic_grants(topic: Topic, namespace: str = DEFAULT_NAMESPACE) -> list[Grant]:
    """The grants one registry row gives; ``*`` rows other than the heartbeat go to every service
    (returned with service ``*``). The heartbeat ``diag/{service}`` goes to each service for its
    own name only (see :func:`grants`)."""
    check_namespace(namespace)
    if topic.name == HEARTBEAT_TOPIC:
        return []
    if topic.placeholder is None:
        owner = topic.publisher
        service = EVERY_SERVICE if owner == EVERY_SERVICE else _service_name(owner, topic.name)
        return [Grant(service, topic.key(namespace), topic.name)]
    if topic.choices is None:
        if topic.publisher == EVERY_SERVICE:
            return [Grant(EVERY_SERVICE, topic.wildcard(namespace), topic.name)]
        return [Grant(_service_name(topic.publisher, topic.name), topic.wildcard(namespace), topic.name)]
    result = []
    for value in topic.choices:
        owner = topic.owner(value)
        service = EVERY_SERVICE if owner == EVERY_SERVICE else _service_name(owner, topic.name)
        result.append(Grant(service, topic.key(namespace, value), topic.name))
    return result


def publishing_services(topics: Iterable[Topic] = TOPICS) -> list[str]:
    """Every service that owns at least one key, sorted, plus :data:`EXTRA_SERVICES`."""
    names = {g.service for t in topics for g in topic_grants(t) if g.service != EVERY_SERVICE}
    return sorted(names | set(EXTRA_SERVICES))


def grants(
    services: Iterable[str] | None = None, namespace: str = DEFAULT_NAMESPACE, topics: Iterable[Topic] = TOPICS
) -> dict[str, list[Grant]]:
    """``{service: grants}`` for each service: the keys it owns, the ``*`` keys, and its own
    heartbeat ``<ns>/diag/<service>``."""
    rows = list(topics)
    names = list(services) if services is not None else publishing_services(rows)
    for name in names:
        if not _SERVICE.match(name):
            raise AclError(f"service name {name!r} must be lower-case letters, digits, _")
    every = [g for t in rows for g in topic_grants(t, namespace)]
    heartbeat = next(t for t in rows if t.name == HEARTBEAT_TOPIC)
    result: dict[str, list[Grant]] = {}
    for name in names:
        own = [g for g in every if g.service in (name, EVERY_SERVICE)]
        own.append(Grant(name, heartbeat.key(namespace, name), heartbeat.name))
        result[name] = [Grant(name, g.key_expr, g.topic) for g in own]
    return result


def owner_of_key(key: str, namespace: str = DEFAULT_NAMESPACE) -> set[str]:
    """The services whose grants cover the concrete ``key`` (for tests and diagnostics)."""
    return {name for name, gs in grants(namespace=namespace).items() if any(key_matches(g.key_expr, key) for g in gs)}
