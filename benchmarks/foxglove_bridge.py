"""What ``surrogate foxglove`` costs the bus, and what a Foxglove client gets from it.

1. ``stalled_client``: the bus latency benchmark's paced phases (``bus_latency._run`` without
   ping-pong: 200 Hz ~300 B joint states and 307 KB camera images, one way, a receiver in its own
   process) in four conditions, alternated over ``--repeats`` with medians compared:
   ``no_bridge``; ``bridge_idle`` (the bridge on the bus, no client); ``reading`` (a Foxglove
   client subscribed to both keys, reading everything); ``stalled`` (the same client stopped with
   SIGSTOP after subscribing, so it reads nothing while the bridge forwards ~60 MB/s towards it).
   Target: ``stalled`` within 10 % of ``bridge_idle`` (p50 and p99; the bridge's own CPU on
   these 2 cores is ``bridge_idle`` against ``no_bridge``). Also the CPU seconds the router and
   the bridge spent per run, per thread group (``cpu_s_per_run``, :mod:`_foxglove_cpu`), and
   ``--bridge-args`` to run the bridge with other flags (before/after: ``--nice 0
   --forward-delay-ms 0``).
2. ``demo``: the demo stack (``compose/demo.yaml`` with its ``foxglove`` service) running; a bus
   probe (its own process) stamps when each joint state and camera frame reaches a plain bus
   subscriber, a Foxglove WebSocket client (this process) when it reaches it; matched by key
   and sim-time stamp: messages per second at each, and the latency the bridge adds.

Clocks: ``time.monotonic_ns()`` is system-wide on Linux, so both processes read the same clock.

  python benchmarks/foxglove_bridge.py [--count 600] [--repeats 3] [--demo-seconds 20] [--json PATH]
      [--skip-demo] [--bridge-args "FLAGS"]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import shlex
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import bus_latency
from _bus_harness import (
    REPO,
    RESULTS,
    child_env,
    free_port,
    percentiles_us,
    router,
    surrogate,
    wait_for_port,
    write_json,
)
from _foxglove_cpu import CpuSnapshot, router_pid
from _foxglove_roles import DEMO_SERVICES, KEYS, bus_probe, full_key, wait_for_services, ws_client

from schemas.registry import topic

TARGET_RATIO = 1.10


# -- phase 1: a stalled client beside the bus latency benchmark --------------------------------
def start_bridge(endpoint: str, extra: list[str]) -> tuple[subprocess.Popen[bytes], int]:
    port = free_port()
    proc = subprocess.Popen(
        surrogate("foxglove", "--port", str(port), "--assets-port", "0", *extra), cwd=REPO, env=child_env(endpoint)
    )
    wait_for_port(port, timeout_s=60)
    return proc, port


def advertise(endpoint: str, until: Path) -> None:
    """Publish a sample on each key every 0.2 s until ``until`` exists (the bridge advertises a
    key when it first carries a sample; the stalled client subscribes once it is advertised)."""
    from services.bus import open_bus
    from services.config import BusConfig

    pixels = bus_latency.image_bytes()
    with open_bus(BusConfig(connect=(endpoint,))) as bus:
        small, large = bus.publisher("sim/joint_states"), bus.publisher("sim/camera/rgb")
        undeclare = bus.declare_alive(topic("sim/camera/rgb").publisher)  # image keys are advertised with it
        deadline = time.monotonic() + 60
        while not until.exists() and time.monotonic() < deadline:
            small.publish(bus_latency.small_message(time.monotonic_ns(), 0))
            large.publish(bus_latency.large_message(time.monotonic_ns(), 0, pixels))
            time.sleep(0.2)
        undeclare()


def latency_run(
    count: int, condition: str, tmp: Path, bridge_args: list[str]
) -> tuple[dict[str, list[int]], dict[str, dict[str, float]]]:
    """One paced run's latencies, and the CPU seconds per thread group of the router and the
    bridge during it."""
    with router() as endpoint:
        bridge = client = None
        try:
            if condition != "no_bridge":
                bridge, port = start_bridge(endpoint, bridge_args)
            if condition in ("reading", "stalled"):
                ready = tmp / "ready"
                ready.unlink(missing_ok=True)
                client = subprocess.Popen(
                    [sys.executable, __file__, "--role", condition, "--port", str(port), "--out", str(ready)]
                )
                advertise(endpoint, ready)
                if not ready.exists():
                    raise RuntimeError(f"the {condition} Foxglove client never subscribed")
                if condition == "stalled":
                    client.send_signal(signal.SIGSTOP)
            pids = {"router": router_pid(endpoint) or 0} | ({"bridge": bridge.pid} if bridge else {})
            before = CpuSnapshot(pids)
            latencies = bus_latency._run(count, endpoint, tmp, ping=False)
            return latencies, CpuSnapshot(pids).since(before)
        finally:
            if client is not None:
                client.send_signal(signal.SIGCONT)
                client.kill()
                client.wait()
            if bridge is not None:
                bridge.terminate()
                bridge.wait(timeout=30)


def stalled_phase(count: int, repeats: int, bridge_args: list[str]) -> dict[str, object]:
    conditions = ("no_bridge", "bridge_idle", "reading", "stalled")
    figures: dict[str, dict[str, list[float]]] = {c: {} for c in conditions}
    cpu: dict[str, list[dict[str, dict[str, float]]]] = {c: [] for c in conditions}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(repeats):
            for condition in conditions if r % 2 == 0 else reversed(conditions):
                latencies, spent = latency_run(count, condition, Path(tmp), bridge_args)
                cpu[condition].append(spent)
                for label in ("small", "large"):
                    stats = percentiles_us(latencies[label][bus_latency.WARMUP :])
                    for q in ("p50_us", "p99_us"):
                        figures[condition].setdefault(f"{label}_{q}", []).append(stats[q])
                    lost = count + bus_latency.WARMUP - len(latencies[label])
                    figures[condition].setdefault(f"{label}_lost", []).append(lost)
                print(
                    f"  repeat {r + 1}/{repeats} {condition}: "
                    + ", ".join(f"{k} {v[-1]:.0f}" for k, v in figures[condition].items())
                    + f"; CPU s {spent}"
                )
    medians = {c: {k: float(statistics.median(v)) for k, v in f.items()} for c, f in figures.items()}

    def ratios(baseline: str) -> dict[str, float]:
        return {
            f"{label}_{q}": round(medians["stalled"][f"{label}_{q}"] / medians[baseline][f"{label}_{q}"], 3)
            for label in ("small", "large")
            for q in ("p50_us", "p99_us")
        }

    to_idle = ratios("bridge_idle")
    return {
        "medians": medians,
        "ratio_stalled_to_bridge_idle": to_idle,
        "ratio_stalled_to_reading": ratios("reading"),
        "ratio_stalled_to_no_bridge": ratios("no_bridge"),
        "cpu_s_per_run": {c: median_cpu(runs) for c, runs in cpu.items()},
        "cpu_run_s": round((count + bus_latency.WARMUP) / bus_latency.RATE_HZ, 2),
        "bridge_args": bridge_args,
        "target_ratio": TARGET_RATIO,
        "within_target": all(v <= TARGET_RATIO for v in to_idle.values()),
        "repeats": repeats,
        "count": count,
    }


def median_cpu(runs: list[dict[str, dict[str, float]]]) -> dict[str, dict[str, float]]:
    """Per process and thread group, the median over runs of the CPU seconds spent in one run."""
    out: dict[str, dict[str, float]] = {}
    for proc in sorted({p for run in runs for p in run}):
        groups = {g for run in runs for g in run.get(proc, {})}
        out[proc] = {g: float(statistics.median(run.get(proc, {}).get(g, 0.0) for run in runs)) for g in groups}
        out[proc] = dict(sorted(out[proc].items(), key=lambda kv: -kv[1]))
    return out


# -- phase 2: the demo stack -------------------------------------------------------------------
def demo_phase(seconds: float) -> dict[str, object]:
    from foxglove_client import FoxgloveClient

    router_port, ws_port = free_port(), free_port()
    endpoint = f"tcp/127.0.0.1:{router_port}"
    with tempfile.TemporaryDirectory() as tmp:
        env = {
            **child_env(endpoint),
            "SURROGATE_ROUTER": endpoint,
            "SURROGATE_FOXGLOVE_PORT": str(ws_port),
            "SURROGATE_FOXGLOVE_ASSETS_PORT": str(free_port()),
            "SURROGATE_RECORDINGS": tmp,
        }
        stack = subprocess.Popen(surrogate("up", "compose/demo.yaml", "--skip-missing"), cwd=REPO, env=env)
        probe_out = Path(tmp) / "probe.json"
        probe = None
        try:
            wait_for_port(ws_port, timeout_s=180)
            wait_for_services(endpoint, DEMO_SERVICES, timeout_s=600)
            probe = subprocess.Popen([sys.executable, __file__, "--role", "probe", "--out", str(probe_out)], env=env)
            arrivals: list[tuple[str, int, int]] = []

            async def session() -> None:
                client = await FoxgloveClient.connect(f"ws://127.0.0.1:{ws_port}")
                deadline = time.monotonic() + 180
                while not all(client.channel_by_topic(full_key(k)) for k in KEYS):
                    if time.monotonic() > deadline:
                        raise RuntimeError("the demo stack's bridge never advertised joint states and camera frames")
                    await client.receive(0.5)
                topics = {}
                for k in KEYS:
                    channel = client.channel_by_topic(full_key(k))
                    assert channel is not None
                    topics[await client.subscribe(channel["id"])] = channel["topic"]
                nonlocal window_s
                started = time.monotonic()
                end = started + seconds
                while time.monotonic() < end:
                    frame = await asyncio.wait_for(client.ws.recv(), 10)
                    now = time.monotonic_ns()
                    if isinstance(frame, bytes) and frame[0] == 1:
                        client.handle(frame)
                        m = client.messages.pop()
                        arrivals.append((topics[m.subscription_id], m.log_time_ns, now))
                window_s = time.monotonic() - started
                await client.ws.close()

            window_s = 0.0
            time.sleep(3.0)  # the probe's subscription in place
            asyncio.run(session())
        finally:
            if probe is not None:
                probe.send_signal(signal.SIGTERM)
                probe.wait(timeout=30)
            stack.send_signal(signal.SIGINT)
            try:
                stack.wait(timeout=120)
            except subprocess.TimeoutExpired:
                stack.kill()
                stack.wait()
        bus_arrivals = {(k, s): t for k, s, t in json.loads(probe_out.read_text())}
    figures: dict[str, object] = {"seconds": round(window_s, 1)}
    for k in KEYS:
        key = full_key(k)
        ws = [(s, t) for topic, s, t in arrivals if topic == key]
        matched = [t - bus_arrivals[(key, s)] for s, t in ws if (key, s) in bus_arrivals]
        span = (ws[-1][1] - ws[0][1]) * 1e-9 if len(ws) > 1 else 0.0
        on_bus = [t for (bk, _), t in bus_arrivals.items() if bk == key and ws and ws[0][1] <= t <= ws[-1][1]]
        figures[k] = {
            "ws_messages_per_s": round((len(ws) - 1) / span, 1) if span else 0.0,
            "bus_messages_per_s": round((len(on_bus) - 1) / span, 1) if span else 0.0,
            "added_latency": percentiles_us(matched) if matched else None,
            "matched": len(matched),
            "ws_messages": len(ws),
        }
    return figures


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--count", type=int, default=600, help="messages per key and run of the latency phase")
    parser.add_argument("--repeats", type=int, default=3, help="runs of each latency condition (alternated)")
    parser.add_argument("--demo-seconds", type=float, default=20.0, help="seconds the client watches the demo stack")
    parser.add_argument("--skip-demo", action="store_true", help="only the stalled-client phase")
    parser.add_argument(
        "--bridge-args",
        default="",
        help="extra flags for the bridge of the latency phase, e.g. '--nice 0 --forward-delay-ms 0' (before/after)",
    )
    parser.add_argument("--json", type=Path, default=RESULTS / "foxglove_bridge.json")
    parser.add_argument(
        "--role", choices=["bench", "reading", "stalled", "probe"], default="bench", help=argparse.SUPPRESS
    )
    parser.add_argument("--port", type=int, help=argparse.SUPPRESS)
    parser.add_argument("--out", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.role in ("reading", "stalled"):
        ws_client(args.port, args.out, reading=args.role == "reading")
        return 0
    if args.role == "probe":
        bus_probe(args.out)
        return 0
    print("phase 1: bus latency with a stalled Foxglove client")
    figures: dict[str, object] = {
        "stalled_client": stalled_phase(args.count, args.repeats, shlex.split(args.bridge_args))
    }
    print(json.dumps(figures["stalled_client"], indent=2))
    if not args.skip_demo:
        print("phase 2: the demo stack watched through the bridge")
        figures["demo"] = demo_phase(args.demo_seconds)
        print(json.dumps(figures["demo"], indent=2))
    write_json(figures, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
