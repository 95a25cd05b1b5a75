"""``surrogate echo KEY``: print the messages on a key as JSON, one per line.

KEY is a registry topic name (``sim/joint_states``; ``cmd/joints/{group}`` means every group),
a concrete key (``cmd/joints/head``) or a key expression (``sim/**``), all relative to the
namespace. Messages are decoded and validated; one that fails is reported on stderr with its key
and reason, and echo carries on.

  surrogate echo sim/clock --count 3
  surrogate echo sim/camera/rgb --no-data       # elide the base64 pixels
  surrogate echo 'bci/**' --raw                 # payloads as received, no validation
"""

from __future__ import annotations

import argparse
import json
import queue
import sys
from typing import Any

from schemas.registry import TOPICS, KeyError_, topic_for_key
from services.bus_api import BusError
from services.codec import DecodeError, decode
from services.config import add_bus_arguments, bus_config_from_args
from services.logs import setup_logging


def key_expression(key: str, namespace: str) -> str:
    """The key expression to subscribe to, relative to ``namespace``."""
    key = key.strip().strip("/")
    if key.startswith(namespace + "/"):
        key = key[len(namespace) + 1 :]
    for t in TOPICS:
        if t.name == key:
            return t.wildcard(namespace)[len(namespace) + 1 :]
    if not key:
        raise ValueError("empty key")
    return key


def base64_fields(key: str, namespace: str) -> set[str]:
    """Top-level fields the key's message type declares as base64 binary (image data)."""
    try:
        model = topic_for_key(key, namespace).model
    except KeyError_:
        return set()
    schema = model.model_json_schema()
    return {name for name, prop in schema.get("properties", {}).items() if prop.get("contentEncoding") == "base64"}


def elide(message: dict[str, Any], fields: set[str]) -> dict[str, Any]:
    """Replace the base64 ``fields`` by a short note of their size."""
    out = dict(message)
    for name in fields:
        value = out.get(name)
        if isinstance(value, str):
            size = len(value) * 3 // 4 - (len(value) - len(value.rstrip("=")))
            out[name] = f"<{size} bytes elided>"
    return out


def format_sample(
    key: str, payload: bytes, namespace: str, raw: bool, no_data: bool, pretty: bool
) -> tuple[str | None, str | None]:
    """``(line for stdout, line for stderr)`` for one sample."""
    indent = 2 if pretty else None
    if raw:
        text = payload.decode("utf-8", errors="replace")
        return json.dumps({"key": key, "bytes": len(payload), "payload": text}, indent=indent), None
    try:
        decoded = decode(key, payload, namespace)
    except DecodeError as exc:
        return None, f"invalid message on {exc.key}: {exc.reason}"
    message = json.loads(decoded.message.model_dump_json())
    if no_data:
        message = elide(message, base64_fields(key, namespace))
    return json.dumps({"key": key, "type": decoded.topic.model.schema_name, "message": message}, indent=indent), None


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="surrogate echo", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("key", help="topic name, key or key expression, relative to the namespace")
    parser.add_argument(
        "--count", type=int, default=0, metavar="N", help="exit after N messages (default: run until Ctrl-C)"
    )
    parser.add_argument(
        "--timeout", type=float, default=0.0, metavar="S", help="exit with status 1 if nothing arrives for S seconds"
    )
    parser.add_argument("--raw", action="store_true", help="print payloads as received, without validation")
    parser.add_argument("--no-data", action="store_true", help="elide base64 binary fields (image pixels)")
    parser.add_argument("--pretty", action="store_true", help="indent the JSON")
    add_bus_arguments(parser)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    setup_logging("echo", "WARNING")
    from services.bus import open_bus

    try:
        bus = open_bus(bus_config_from_args(args, role="evaluator"))
    except BusError as exc:
        print(f"surrogate echo: {exc}", file=sys.stderr)
        return 2
    with bus:
        try:
            expr = key_expression(args.key, bus.namespace)
        except ValueError as exc:
            print(f"surrogate echo: {exc}", file=sys.stderr)
            return 2
        samples: queue.SimpleQueue[tuple[str, bytes]] = queue.SimpleQueue()
        cancel = bus.subscribe_raw(expr, lambda key, payload: samples.put((key, payload)))
        printed = 0
        try:
            while args.count <= 0 or printed < args.count:
                try:
                    key, payload = samples.get(timeout=args.timeout if args.timeout > 0 else None)
                except queue.Empty:
                    print(f"surrogate echo: nothing on {bus.namespace}/{expr} for {args.timeout:g} s", file=sys.stderr)
                    return 1
                out, err = format_sample(key, payload, bus.namespace, args.raw, args.no_data, args.pretty)
                if err is not None:
                    print(err, file=sys.stderr, flush=True)
                if out is not None:
                    print(out, flush=True)
                    printed += 1
        except KeyboardInterrupt:
            pass
        except BrokenPipeError:  # `surrogate echo ... | head`
            sys.stderr.close()
        finally:
            cancel()
    return 0


if __name__ == "__main__":
    sys.exit(main())
