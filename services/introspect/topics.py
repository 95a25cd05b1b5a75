"""``surrogate topics``: listen to ``<ns>/**`` for a moment and list what is live.

For every key heard: its message type (from the registry), rate [Hz], bandwidth, how many
messages and how many of them failed validation; then the liveliness tokens present (the
services that are up).

  surrogate topics                  # listen 2 s
  surrogate topics --window 5 --json topics.json
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time
from pathlib import Path

from schemas.registry import health_key
from services.bus_api import BusError
from services.config import add_bus_arguments, bus_config_from_args
from services.introspect.traffic import TrafficCounter, format_table, human_bytes
from services.logs import setup_logging


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="surrogate topics", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--window", type=float, default=2.0, metavar="S", help="seconds to listen (default 2)")
    parser.add_argument("--json", type=Path, metavar="PATH", help="also write the table as JSON")
    add_bus_arguments(parser)
    return parser


def render(rows: list[dict[str, object]], tokens: list[str], namespace: str, window_s: float) -> str:
    table = [
        [
            str(r["key"]),
            str(r["type"]),
            f"{r['rate_hz']:.1f}",
            human_bytes(float(r["bytes_per_s"])) + "/s",  # type: ignore[arg-type]
            str(r["messages"]),
            str(r["invalid"]),
        ]
        for r in rows
    ]
    lines = [f"{len(rows)} live keys in {namespace!r} over {window_s:g} s"]
    if rows:
        lines.append(format_table(["key", "type", "Hz", "bandwidth", "msgs", "invalid"], table, right={2, 3, 4, 5}))
    for r in rows:
        if r["invalid"]:
            lines.append(f"  {r['key']}: last invalid sample: {r['last_invalid_reason']}")
    lines.append("")
    lines.append(f"{len(tokens)} liveliness tokens: " + (", ".join(health_key(t, namespace) for t in tokens) or "none"))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    setup_logging("topics", "WARNING")
    from services.bus import open_bus

    try:
        bus = open_bus(bus_config_from_args(args, role="evaluator"))
    except BusError as exc:
        print(f"surrogate topics: {exc}", file=sys.stderr)
        return 2
    with bus:
        counter = TrafficCounter(bus.namespace)
        lock = threading.Lock()

        def on_sample(key: str, payload: bytes) -> None:
            now = time.monotonic()
            with lock:
                counter.add(key, payload, now)

        cancel = bus.subscribe_raw("**", on_sample)
        time.sleep(args.window)
        cancel()
        tokens = sorted(bus.alive_services(timeout=1.0))
        with lock:
            rows = counter.rows(args.window)
        print(render(rows, tokens, bus.namespace, args.window))
        if args.json:
            args.json.write_text(
                json.dumps(
                    {"namespace": bus.namespace, "window_s": args.window, "keys": rows, "liveliness": tokens}, indent=2
                )
                + "\n"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
