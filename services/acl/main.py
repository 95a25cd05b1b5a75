"""``surrogate acl generate --out DIR``: router configs with access control, credentials for every
service and, for several hosts, TLS certificates for the links between their routers.

  surrogate acl generate --out deploy/                                   # one machine, ACL only
  surrogate acl generate --out deploy/ --host robot=10.0.0.5 --host operator=10.0.0.7

Then run each host's router with ``--config DIR/<host>/router.json5`` and its stack with
``surrogate up STACK --credentials DIR/<host>/clients`` (docs/deployment.md).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from schemas.registry import DEFAULT_NAMESPACE, KeyError_
from services.acl.certificates import CertificateError
from services.acl.deployment import TLS_PORT, Host, generate
from services.acl.owners import AclError


def _host(text: str) -> Host:
    try:
        return Host.parse(text)
    except ValueError as exc:  # argparse shows an ArgumentTypeError's message, not a ValueError's
        raise argparse.ArgumentTypeError(str(exc)) from exc


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="surrogate acl", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    commands = parser.add_subparsers(dest="command", required=True)
    gen = commands.add_parser("generate", help="write router configs, credentials and certificates")
    gen.add_argument("--out", type=Path, required=True, help="folder to write into (created)")
    gen.add_argument(
        "--host",
        action="append",
        type=_host,
        metavar="NAME=ADDR[,ADDR]",
        help="a machine and its addresses (repeatable; the first is the one the others connect to); "
        "with none, one loopback router without TLS",
    )
    gen.add_argument("--namespace", default=DEFAULT_NAMESPACE, help=f"key prefix (default {DEFAULT_NAMESPACE!r})")
    gen.add_argument("--tls-port", type=int, default=TLS_PORT, help=f"the first host's TLS port (default {TLS_PORT})")
    gen.add_argument("--service", action="append", help="make credentials for these services only (repeatable)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.out.exists() and any(args.out.iterdir()):
        print(f"surrogate acl: {args.out} is not empty; give a new folder (passwords are not reused)", file=sys.stderr)
        return 2
    try:
        configs = generate(args.out, args.host, args.namespace, args.service, args.tls_port)
    except (AclError, KeyError_, CertificateError, ValueError) as exc:
        print(f"surrogate acl: {exc}", file=sys.stderr)
        return 2
    for host, path in configs.items():
        print(f"{host}: router config {path}, client configs in {path.parent / 'clients'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
