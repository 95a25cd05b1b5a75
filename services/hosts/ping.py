"""``python -m services.hosts.ping pinger|echoer``: round trips through the routers, for
``benchmarks/two_hosts.py``.

The pinger puts ``--count`` payloads of ``--size`` bytes at ``--rate-hz`` on ``lockstep/ack``
(a key every authenticated service may publish); the echoer (user ``experiment``) sends each
back on its own heartbeat key ``diag/experiment``. Raw bytes (no validation), so what is timed is
the bus and the routers. The pinger prints one JSON line: the round-trip times [ns].
"""

from __future__ import annotations

import argparse
import json
import struct
import sys
import threading
import time

from schemas.registry import key_for, split_namespace, topic
from services.config import add_bus_arguments, bus_config_from_args

PING = topic("lockstep/ack")
ECHOER = "experiment"
STOP = b"stop"


def run_echoer(args: argparse.Namespace) -> int:
    from services.bus import open_bus

    done = threading.Event()
    with open_bus(bus_config_from_args(args, role="evaluator")) as bus:
        pong_key = key_for("diag/{service}", bus.namespace, ECHOER)

        def echo(_key: str, payload: bytes) -> None:
            if payload == STOP:
                done.set()
                return
            bus.put_raw(pong_key, payload)

        bus.subscribe_raw(PING.name, echo)
        print("echoer ready", flush=True)
        done.wait(args.timeout_s)
    return 0


def run_pinger(args: argparse.Namespace) -> int:
    from services.bus import open_bus

    rtts: list[int] = []
    sent: dict[int, int] = {}
    with open_bus(bus_config_from_args(args, role="evaluator")) as bus:
        ping_key = PING.key(bus.namespace)

        def pong(_key: str, payload: bytes) -> None:
            now = time.perf_counter_ns()
            (seq,) = struct.unpack_from("<Q", payload)
            if seq in sent:
                rtts.append(now - sent.pop(seq))

        pong_name = split_namespace(key_for("diag/{service}", bus.namespace, ECHOER), bus.namespace)
        assert pong_name is not None
        bus.subscribe_raw(pong_name, pong)
        padding = b"\0" * max(0, args.size - 8)
        for _ in range(50):  # until the echoer answers (its subscription may still be spreading)
            sent[2**63] = time.perf_counter_ns()
            bus.put_raw(ping_key, struct.pack("<Q", 2**63) + padding)
            time.sleep(0.1)
            if rtts:
                break
        rtts.clear()
        period = 1.0 / args.rate_hz
        start = time.perf_counter()
        for seq in range(args.count):
            time.sleep(max(0.0, start + seq * period - time.perf_counter()))
            sent[seq] = time.perf_counter_ns()
            bus.put_raw(ping_key, struct.pack("<Q", seq) + padding)
        time.sleep(1.0)
        bus.put_raw(ping_key, STOP)
        time.sleep(0.2)
    print(json.dumps({"sent": args.count, "answered": len(rtts), "rtt_ns": rtts}), flush=True)
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m services.hosts.ping", description=__doc__)
    parser.add_argument("role", choices=["pinger", "echoer"])
    parser.add_argument("--count", type=int, default=1000)
    parser.add_argument("--size", type=int, default=300, help="payload [bytes]")
    parser.add_argument("--rate-hz", type=float, default=200.0)
    parser.add_argument("--timeout-s", type=float, default=120.0, help="the echoer gives up after this")
    add_bus_arguments(parser)
    args = parser.parse_args(argv)
    return run_echoer(args) if args.role == "echoer" else run_pinger(args)


if __name__ == "__main__":
    sys.exit(main())
