"""``surrogate demo`` (the README's ``make demo``): run the stack, record it, show what was recorded.

Until the drink experiment exists this starts ``compose/demo.yaml`` with every service that is
built (the others are left out with a note), records ``--duration`` seconds of traffic (default
8), stops everything in order (the recorder last, so the file is closed), reads the MCAP back
with the official ``mcap`` reader and prints one row per channel. Headless: ``MUJOCO_GL=egl``.

  surrogate demo
  surrogate demo --duration 20 --out recordings/mine.mcap --json recordings/mine.summary.json
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import sys
import time
from pathlib import Path
from typing import Any

from services.config import DEFAULT_ROUTER
from services.introspect.traffic import format_table, human_bytes
from services.supervisor.readiness import parse_tcp_endpoint, tcp_accepts

REPO = Path(__file__).resolve().parents[1]
DEFAULT_STACK = REPO / "compose" / "demo.yaml"


def free_loopback_endpoint() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def summarise(path: Path) -> dict[str, Any]:
    """Channels, schemas and message counts of a recording, read back message by message."""
    from mcap.reader import make_reader

    channels: dict[str, dict[str, Any]] = {}
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        metadata = [m.name for m in reader.iter_metadata()]
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            entry = channels.setdefault(
                channel.topic,
                {
                    "topic": channel.topic,
                    "schema": schema.name if schema is not None else "",
                    "encoding": channel.message_encoding,
                    "messages": 0,
                    "bytes": 0,
                    "first_ns": message.log_time,
                    "last_ns": message.log_time,
                },
            )
            entry["messages"] += 1
            entry["bytes"] += len(message.data)
            entry["first_ns"] = min(entry["first_ns"], message.log_time)
            entry["last_ns"] = max(entry["last_ns"], message.log_time)
    stats = summary.statistics if summary is not None else None
    total = sum(c["messages"] for c in channels.values())
    if stats is not None and stats.message_count != total:
        raise ValueError(f"{path}: statistics say {stats.message_count} messages, reading found {total}")
    span_ns = (stats.message_end_time - stats.message_start_time) if stats is not None and total else 0
    return {
        "path": str(path),
        "size_bytes": path.stat().st_size,
        "messages": total,
        "duration_s": span_ns / 1e9,
        "metadata": metadata,
        "channels": sorted(channels.values(), key=lambda c: c["topic"]),
    }


def render(summary: dict[str, Any]) -> str:
    rows = []
    for c in summary["channels"]:
        span_s = (c["last_ns"] - c["first_ns"]) / 1e9
        rate = (c["messages"] - 1) / span_s if c["messages"] > 2 and span_s > 0 else 0.0
        rows.append(
            [c["topic"], c["schema"], str(c["messages"]), f"{rate:.1f}" if rate else "-", human_bytes(c["bytes"])]
        )
    table = format_table(["channel", "schema", "messages", "Hz", "size"], rows, right={2, 3, 4})
    path = summary["path"]
    return "\n".join(
        [
            "",
            f"Recording: {path}",
            f"  {summary['messages']} messages on {len(summary['channels'])} channels over {summary['duration_s']:.1f} s, "
            f"{human_bytes(summary['size_bytes'])} on disk; metadata records: {', '.join(summary['metadata']) or 'none'}",
            "",
            table,
            "",
            "Open it in Foxglove: Open local file... (or drag the file onto the window) and pick",
            f"  {path}",
            "Images and frames use Foxglove's schemas (foxglove.CompressedImage, ...), so Image and 3D panels show them.",
            f"Replay it onto the bus: surrogate replay {path}",
        ]
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="surrogate demo", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--duration", type=float, default=8.0, metavar="S", help="seconds of traffic to record (default 8)"
    )
    parser.add_argument("--stack", type=Path, default=DEFAULT_STACK, help="stack file (default compose/demo.yaml)")
    parser.add_argument("--out", type=Path, help="recording path (default recordings/demo-<date>-<time>.mcap)")
    parser.add_argument(
        "--connect",
        metavar="ENDPOINT",
        help=f"router endpoint for the stack's router (default {DEFAULT_ROUTER}, or a free port if taken)",
    )
    parser.add_argument("--json", type=Path, metavar="PATH", help="also write the summary as JSON")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    os.environ.setdefault("MUJOCO_GL", "egl")
    endpoint = args.connect or DEFAULT_ROUTER
    if args.connect is None and tcp_accepts(endpoint):
        endpoint = free_loopback_endpoint()
        host, port = parse_tcp_endpoint(DEFAULT_ROUTER)
        print(f"demo: {host}:{port} is taken (another stack?); this demo's router uses {endpoint}")
    stamp = time.strftime("%Y%m%d-%H%M%S")  # a file name, not a message stamp
    out = (args.out or REPO / "recordings" / f"demo-{stamp}.mcap").resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    os.environ["SURROGATE_RECORDING"] = str(out)

    from services.supervisor import main as up

    status = up.main([str(args.stack), "--skip-missing", "--duration", str(args.duration), "--connect", endpoint])
    if not out.exists():
        print(f"demo: no recording was written (the stack exited with status {status})", file=sys.stderr)
        return 1
    try:
        summary = summarise(out)
    except Exception as exc:  # a recording that does not read back is the demo's failure
        print(f"demo: the recording {out} does not read back: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
    print(render(summary))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(summary, indent=2) + "\n")
    if summary["messages"] == 0:
        print("demo: the recording holds no messages", file=sys.stderr)
        return 1
    return status


if __name__ == "__main__":
    sys.exit(main())
