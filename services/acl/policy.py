"""The router's ``access_control`` section, built from the grants in :mod:`services.acl.owners`.

Zenoh 1.x access control (``access_control: {enabled, default_permission, rules, subjects,
policies}``) with ``default_permission: deny``: a message no rule allows is dropped by the router.
Everyone authenticated may subscribe, query, reply and declare liveliness tokens under the
namespace, and receives every put (egress); a put *into* the router (ingress) is allowed only on
the keys the sender's user owns. The other routers of a deployment may send anything: they
forward what their own clients were allowed to publish. Routers are recognised by the common name
of their TLS certificate (``router_<host>``, checked by mutual TLS): user-password authentication
runs one way only (the side that connects proves itself), so a router that accepted a link has no
user name for the router that dialled it, but both have each other's certificate.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from schemas.registry import DEFAULT_NAMESPACE, check_namespace
from services.acl.owners import Grant

READ_MESSAGES: tuple[str, ...] = (
    "declare_subscriber",
    "query",
    "declare_queryable",
    "reply",
    "liveliness_token",
    "declare_liveliness_subscriber",
    "liveliness_query",
)
"""Messages every authenticated session may send and receive: reading is not what the ACL guards
(evaluation-only keys are refused by the bus itself, see docs/architecture.md)."""
WRITE_MESSAGES: tuple[str, ...] = ("put", "delete")
ROUTER_USER_PREFIX = "router_"


def _rule(rule_id: str, messages: Iterable[str], flows: Iterable[str], key_exprs: Iterable[str]) -> dict[str, Any]:
    return {
        "id": rule_id,
        "messages": list(messages),
        "flows": list(flows),
        "permission": "allow",
        "key_exprs": sorted(set(key_exprs)),
    }


def access_control(
    grants_by_service: Mapping[str, list[Grant]],
    routers: Iterable[str] = (),
    namespace: str = DEFAULT_NAMESPACE,
) -> dict[str, Any]:
    """The ``access_control`` object of a router's config.

    ``grants_by_service``: ``{user name: grants}`` (one user per service); ``routers``: the common
    names of the routers' certificates (each must start with ``router_``)."""
    check_namespace(namespace)
    router_users = list(routers)
    for name in router_users:
        if not name.startswith(ROUTER_USER_PREFIX):
            raise ValueError(f"router user {name!r} must start with {ROUTER_USER_PREFIX!r}")
    clash = set(router_users) & set(grants_by_service)
    if clash:
        raise ValueError(f"{sorted(clash)} named both as a router and as a service")
    everything = f"{namespace}/**"
    rules = [
        _rule("read", READ_MESSAGES, ("ingress", "egress"), [everything]),
        _rule("deliver", WRITE_MESSAGES, ("egress",), [everything]),
    ]
    subjects: list[dict[str, Any]] = [{"id": "services", "usernames": list(grants_by_service)}]
    policies: list[dict[str, Any]] = [{"rules": ["read", "deliver"], "subjects": ["services"]}]
    for service, service_grants in grants_by_service.items():
        if not service_grants:
            continue
        rules.append(_rule(f"publish_{service}", WRITE_MESSAGES, ("ingress",), [g.key_expr for g in service_grants]))
        subjects.append({"id": f"user_{service}", "usernames": [service]})
        policies.append({"rules": [f"publish_{service}"], "subjects": [f"user_{service}"]})
    if router_users:
        rules.append(_rule("forward", WRITE_MESSAGES, ("ingress",), [everything]))
        subjects.append({"id": "routers", "cert_common_names": router_users})
        policies.append({"rules": ["read", "deliver", "forward"], "subjects": ["routers"]})
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    }
