"""``surrogate router``: the Zenoh router every Surrogate service connects to.

Listens on ``tcp/127.0.0.1:7447`` by default with multicast scouting off; the full configuration
lives in ``compose/zenoh-router.json5`` (pass another with ``--config``).
"""

from __future__ import annotations

import argparse
import sys
import threading
from pathlib import Path

from services.bus_api import BusError
from services.config import DEFAULT_ROUTER
from services.logs import setup_logging
from services.runtime import install_stop_signals

DEFAULT_CONFIG = Path(__file__).resolve().parents[2] / "compose" / "zenoh-router.json5"
ACCESS_CONTROL_LOG = "warn,zenoh::net::routing::interceptor::access_control=trace"
"""Zenoh's warnings (a TLS peer without a certificate: ``peer sent no certificates``), and its
access-control decisions, which it logs at trace level only, refused ones as
``<zid> on ...+Username(ui)+... is unauthorized to Put (ingress) on surrogate/bci/intent``."""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="surrogate router", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--listen",
        action="append",
        metavar="ENDPOINT",
        help=f"endpoint to listen on (repeatable; replaces the config's; default: the config's, else {DEFAULT_ROUTER})",
    )
    parser.add_argument(
        "--config",
        type=Path,
        default=None,
        help="Zenoh JSON5 router config (default compose/zenoh-router.json5 when present)",
    )
    parser.add_argument("--log-level", default=None)
    parser.add_argument(
        "--log-refusals",
        action="store_true",
        help="log every message the access control refuses (Zenoh's own log on stderr; it also logs the "
        "messages it lets through, so keep this for audits and tests)",
    )
    args = parser.parse_args(argv)
    log = setup_logging("router", args.log_level)
    config = args.config or (DEFAULT_CONFIG if DEFAULT_CONFIG.exists() else None)
    if config is not None and not config.exists():
        parser.error(f"router config {config} does not exist")
    from services.bus import run_router, start_zenoh_log  # only main() pulls zenoh in

    if args.log_refusals:
        start_zenoh_log(ACCESS_CONTROL_LOG)

    stop = threading.Event()
    install_stop_signals(stop)
    try:
        if not args.listen and config is not None:
            log.info("listening on the endpoints in %s", config)
        # --listen replaces the config's endpoints; without it a config keeps its own (a generated
        # config listens on loopback and on the TLS port for the other hosts' routers)
        run_router(args.listen or ([] if config is not None else [DEFAULT_ROUTER]), config, stop)
    except BusError as exc:
        log.error("%s", exc)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
