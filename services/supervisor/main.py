"""``surrogate up compose/<stack>.yaml``: run a stack of services (see ``docs/deployment.md``).

Starts services in dependency order, waiting for each one's readiness (its liveliness token
``<ns>/health/<service>``, or for the router a TCP port that accepts); prefixes their output;
restarts a crashed service with backoff while the rest keep running; on Ctrl-C or SIGTERM stops
everything in reverse order, the recorder last so its file is closed. A second Ctrl-C skips
the grace periods (SIGKILL).
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
from pathlib import Path

from services.config import DEFAULT_ROUTER, BusConfig, zenoh_config_from_env
from services.logs import setup_logging
from services.supervisor.commands import without_missing
from services.supervisor.logs import PrefixedOutput
from services.supervisor.stack import Stack, StackError, load_stack, select, start_order
from services.supervisor.supervisor import Supervisor


def _names(values: list[str] | None) -> list[str]:
    return [n.strip() for v in values or [] for n in v.split(",") if n.strip()]


def prepare_stack(path: Path, only: list[str], without: list[str], skip_missing: bool) -> tuple[Stack, list[str]]:
    """Load, drop services not built yet (``skip_missing``) or refuse them, apply --only/--except."""
    stack = load_stack(path)
    stack, notes = without_missing(stack)
    if notes and not skip_missing:
        raise StackError(
            f"{path}: some services cannot run here:\n  " + "\n  ".join(notes) + "\n(--skip-missing runs the rest)"
        )
    return select(stack, only, without), notes


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="surrogate up", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("stack", type=Path, help="stack file, e.g. compose/backbone.yaml")
    parser.add_argument(
        "--namespace", help="key prefix for every service (env SURROGATE_NAMESPACE; default 'surrogate')"
    )
    parser.add_argument(
        "--connect",
        action="append",
        metavar="ENDPOINT",
        help=f"router endpoint for every service (repeatable; env SURROGATE_CONNECT; default {DEFAULT_ROUTER})",
    )
    parser.add_argument(
        "--duration", type=float, metavar="S", help="stop by itself S seconds after every service is ready"
    )
    parser.add_argument(
        "--only",
        action="append",
        metavar="NAMES",
        help="run only these services (comma-separated) and what they depend on",
    )
    parser.add_argument(
        "--except",
        dest="without",
        action="append",
        metavar="NAMES",
        help="leave these services out (e.g. a router that runs on another host)",
    )
    parser.add_argument(
        "--skip-missing",
        action="store_true",
        help="leave out services whose command is not built yet (and what depends on them)",
    )
    parser.add_argument("--colour", choices=["auto", "always", "never"], default="auto", help="colour the prefixes")
    parser.add_argument(
        "--check", action="store_true", help="validate the stack file, print the start and stop order, exit"
    )
    return parser


def bus_config(args: argparse.Namespace) -> BusConfig:
    env_connect = os.environ.get("SURROGATE_CONNECT")
    connect = _names(args.connect) or (env_connect.split(",") if env_connect else [DEFAULT_ROUTER])
    namespace = args.namespace or os.environ.get("SURROGATE_NAMESPACE") or "surrogate"
    return BusConfig(
        connect=tuple(connect), namespace=namespace, wait_for_router_s=10.0, config_file=zenoh_config_from_env()
    )


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    setup_logging("up", os.environ.get("SURROGATE_LOG", "WARNING"))
    try:
        stack, notes = prepare_stack(args.stack, _names(args.only), _names(args.without), args.skip_missing)
        cfg = bus_config(args)
    except (StackError, ValueError) as exc:
        print(f"surrogate up: {exc}", file=sys.stderr)
        return 2
    for note in notes:
        print(f"surrogate up: {note}", file=sys.stderr)
    if args.check:
        from services.supervisor.stack import stop_order

        print(f"stack {stack.name!r}: {len(stack.services)} services")
        print("start order: " + ", ".join(start_order(stack)))
        print("stop order:  " + ", ".join(stop_order(stack)))
        return 0
    colour = {"auto": None, "always": True, "never": False}[args.colour]
    out = PrefixedOutput(stack.services, colour=colour)
    from services.bus import open_bus  # zenoh only once we run

    try:
        stack_file = args.stack.resolve()
        cwd = str((stack_file.parent / stack.working_dir).resolve())
        supervisor = Supervisor(stack, cfg, open_bus, out, stack_file=str(stack_file), cwd=cwd)
    except StackError as exc:
        print(f"surrogate up: {exc}", file=sys.stderr)
        return 2
    stop, force = threading.Event(), threading.Event()

    def on_signal(signum: int, _frame: object) -> None:
        if stop.is_set():
            force.set()
            out.say("second signal: killing without grace")
        else:
            stop.set()
            out.say(f"{signal.Signals(signum).name}: stopping every service (again to kill at once)")

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    out.say(f"stack {stack.name!r} from {args.stack}: {', '.join(start_order(stack))} ({cfg.describe()})")
    return supervisor.run(stop, force, args.duration)


if __name__ == "__main__":
    sys.exit(main())
