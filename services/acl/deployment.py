"""Write a deployment's router configs, credentials and certificates (``surrogate acl generate``).

Layout of ``out`` (one folder per host; a single host without TLS when no host is named)::

    ca/ca.pem, ca/ca.key                 the deployment's certificate authority (TLS only)
    <host>/router.json5                  that host's router: ACL, usrpwd dictionary, TLS link
    <host>/credentials.txt               user:password lines (the router's dictionary_file)
    <host>/tls/router_<host>.{pem,key}   the router's certificate (TLS only)
    <host>/clients/<service>.json5       a service's Zenoh client config: its user and password

The first host listens for the others on ``tls/<its first address>:<tls_port>``; every other
host's router connects to it (a star: Zenoh routers forward between themselves). Every router
listens for its own services on ``tcp/127.0.0.1:<local_port>`` only.
"""

from __future__ import annotations

import json
import secrets
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from schemas.registry import DEFAULT_NAMESPACE
from services.acl.certificates import make_authority, make_router_certificate
from services.acl.owners import grants
from services.acl.policy import ROUTER_USER_PREFIX, access_control

LOCAL_PORT = 7447
TLS_PORT = 7448


@dataclass(frozen=True)
class Host:
    """A machine of the deployment: its name (``robot``) and the addresses others reach it by."""

    name: str
    addresses: tuple[str, ...] = field(default_factory=tuple)

    @classmethod
    def parse(cls, text: str) -> Host:
        """``NAME=ADDR[,ADDR...]`` (e.g. ``robot=10.0.0.5,robot.local``)."""
        name, sep, rest = text.partition("=")
        addresses = tuple(a for a in rest.split(",") if a)
        if not sep or not name or not addresses or not name.isidentifier() or not name.islower():
            raise ValueError(
                f"host {text!r} is not NAME=ADDRESS[,ADDRESS...] with a lower-case name, e.g. robot=10.0.0.5"
            )
        return cls(name, addresses)


def _write(path: Path, content: str, private: bool = False) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(content)
    if private:
        path.chmod(0o600)
    return path


def _router_config(
    host: Host,
    hub: Host,
    tls_port: int | None,
    out: Path,
    credentials: Path,
    acl: dict[str, Any],
    passwords: dict[str, str],
) -> dict[str, Any]:
    listen = [f"tcp/127.0.0.1:{LOCAL_PORT}"]
    tls = tls_port is not None
    config: dict[str, Any] = {"mode": "router", "scouting": {"multicast": {"enabled": False}}}
    user = f"{ROUTER_USER_PREFIX}{host.name}"
    auth: dict[str, Any] = {"dictionary_file": str(credentials.resolve())}
    if tls:
        auth |= {"user": user, "password": passwords[user]}
        tls_dir = out / host.name / "tls"
        config["transport"] = {
            "auth": {"usrpwd": auth},
            "link": {
                "tls": {
                    "root_ca_certificate": str((tls_dir / "ca.pem").resolve()),
                    "listen_certificate": str((tls_dir / f"{user}.pem").resolve()),
                    "listen_private_key": str((tls_dir / f"{user}.key").resolve()),
                    "connect_certificate": str((tls_dir / f"{user}.pem").resolve()),
                    "connect_private_key": str((tls_dir / f"{user}.key").resolve()),
                    "enable_mtls": True,
                    "verify_name_on_connect": True,
                }
            },
        }
        if host == hub:
            listen.append(f"tls/{host.addresses[0]}:{tls_port}")
        else:
            config["connect"] = {"endpoints": [f"tls/{hub.addresses[0]}:{tls_port}"]}
    else:
        config["transport"] = {"auth": {"usrpwd": auth}}
    config["listen"] = {"endpoints": listen}
    config["access_control"] = acl
    return config


def generate(
    out: Path,
    hosts: list[Host] | None = None,
    namespace: str = DEFAULT_NAMESPACE,
    services: list[str] | None = None,
    tls_port: int = TLS_PORT,
) -> dict[str, Path]:
    """Write everything into ``out``; returns ``{host name: its router config path}``.

    ``hosts``: none (one loopback router, ACL without TLS, files in ``out/local``) or the
    machines, the first being the one the others connect to. ``services``: user names to make
    (default: every service of the registry's publisher column, plus the recorder, the supervisor,
    introspection and experiments). ``tls_port``: where the first host's router listens for the
    others."""
    tls = bool(hosts)
    machines = hosts or [Host("local")]
    if len({h.name for h in machines}) != len(machines):
        raise ValueError(f"host names must differ: {[h.name for h in machines]}")
    by_service = grants(services, namespace)
    router_users = [f"{ROUTER_USER_PREFIX}{h.name}" for h in machines] if tls else []
    acl = access_control(by_service, router_users, namespace)
    passwords = {user: secrets.token_urlsafe(24) for user in [*by_service, *router_users]}
    dictionary = "".join(f"{user}:{password}\n" for user, password in passwords.items())
    if tls:
        ca_cert = make_authority(out / "ca")
    configs = {}
    for host in machines:
        folder = out / host.name
        credentials = _write(folder / "credentials.txt", dictionary, private=True)
        if tls:
            tls_dir = folder / "tls"
            make_router_certificate(out / "ca", tls_dir, f"{ROUTER_USER_PREFIX}{host.name}", list(host.addresses))
            _write(tls_dir / "ca.pem", ca_cert.read_text())
        config = _router_config(host, machines[0], tls_port if tls else None, out, credentials, acl, passwords)
        configs[host.name] = _write(folder / "router.json5", json.dumps(config, indent=2) + "\n", private=True)
        for service in by_service:
            client = {"transport": {"auth": {"usrpwd": {"user": service, "password": passwords[service]}}}}
            _write(folder / "clients" / f"{service}.json5", json.dumps(client, indent=2) + "\n", private=True)
    return configs
