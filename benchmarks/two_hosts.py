"""Cross-host latency: round trips between a robot host and an operator host (two network
namespaces joined by a veth pair, routers linked by mutual TLS with access control, as
``tests/test_hosts_two_namespaces.py`` runs them), against the same round trip on one host.

  sudo python benchmarks/two_hosts.py                      # 1000 pings of 300 B and 100 of 900 KB at 200 / 15 Hz
  sudo python benchmarks/two_hosts.py --count 2000 --json out/two_hosts.json

Each row: the pinger on the robot host puts a payload, an echoer sends it back, the pinger times
the round trip. Two links: ``tls+acl`` (the generated deployment: mutual TLS between the
routers, usrpwd, access control) and ``tcp`` (the same routers with none of it). ``same host``: the echoer on the robot host too (client -> router -> client and
back); ``cross host``: on the operator host (client -> robot router -> TLS -> operator router ->
client, and back). One way ~ half the round trip. Needs root (``ip netns``).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _bus_harness import REPO, percentiles_us, table, write_json

sys.path.insert(0, str(REPO))
from services.acl.deployment import Host, generate
from services.hosts.netns import TwoHosts, why_not_available
from services.hosts.stacks import host_env, start_on

CASES = [("small", 300, 200.0), ("camera frame", 921_600, 15.0)]
"""(name, payload [bytes], rate [Hz]): a joint state's size at the sim's rate; a 640x480 rgb8
frame at the camera's rate."""


def measure(
    hosts: TwoHosts, deploy: Path, logs: Path, echo_on: str, size: int, rate_hz: float, count: int
) -> list[int]:
    host = "robot" if echo_on == hosts.robot else "operator"
    echo_env = host_env(deploy, host, {"SURROGATE_ZENOH_CONFIG": str(deploy / host / "clients" / "experiment.json5")})
    echoer = start_on(hosts, echo_on, f"echoer_{host}_{size}", ["echoer"], echo_env, logs, "services.hosts.ping")
    try:
        echoer.wait_for_line("echoer ready", 20)
        ping_env = host_env(deploy, "robot", {"SURROGATE_ZENOH_CONFIG": str(deploy / "robot/clients/introspect.json5")})
        options = ["--count", str(count), "--size", str(size), "--rate-hz", str(rate_hz)]
        result = subprocess.run(
            [*hosts.exec_prefix(hosts.robot), sys.executable, "-m", "services.hosts.ping", "pinger", *options],
            cwd=REPO,
            env=ping_env,
            capture_output=True,
            text=True,
            timeout=count / rate_hz + 60,
        )
        if result.returncode != 0:
            raise RuntimeError(f"pinger failed: {result.stderr[-2000:]}")
        figures = json.loads(result.stdout.strip().splitlines()[-1])
        return list(figures["rtt_ns"])
    finally:
        echoer.stop(10)


def write_plain(folder: Path, hosts: TwoHosts) -> Path:
    """The same two routers without TLS, credentials or access control (the compose/ quick start's
    configs with the namespaces' addresses), in the generated layout so ``measure`` runs as is."""
    port = 7448
    configs = {
        "robot": {"listen": {"endpoints": ["tcp/127.0.0.1:7447", f"tcp/{hosts.robot_address}:{port}"]}},
        "operator": {
            "listen": {"endpoints": ["tcp/127.0.0.1:7447"]},
            "connect": {"endpoints": [f"tcp/{hosts.robot_address}:{port}"]},
        },
    }
    for host, config in configs.items():
        (folder / host / "clients").mkdir(parents=True)
        config |= {"mode": "router", "scouting": {"multicast": {"enabled": False}}}
        (folder / host / "router.json5").write_text(json.dumps(config))
        for user in ("experiment", "introspect"):
            (folder / host / "clients" / f"{user}.json5").write_text("{}")
    return folder


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--count", type=int, default=1000, help="pings of the small payload (a tenth for frames)")
    parser.add_argument("--json", type=Path, help="write the figures here")
    args = parser.parse_args(argv)
    reason = why_not_available()
    if reason is not None:
        print(f"two_hosts: {reason}", file=sys.stderr)
        return 2
    hosts = TwoHosts(f"srgb{os.getpid() % 10000}")
    rows, figures = [], {}
    with tempfile.TemporaryDirectory(prefix="two-hosts-") as tmp, hosts:
        logs = Path(tmp)
        secured = generate(
            logs / "secured", [Host("robot", (hosts.robot_address,)), Host("operator", (hosts.operator_address,))]
        )
        links = {"tls+acl": secured["robot"].parents[1], "tcp": write_plain(logs / "plain", hosts)}
        for link, deploy in links.items():
            routers = [
                start_on(hosts, ns, f"router_{link}_{h}", ["router", "--config", str(deploy / h / "router.json5")],
                         host_env(deploy, h), logs)
                for ns, h in ((hosts.robot, "robot"), (hosts.operator, "operator"))
            ]  # fmt: skip
            try:
                time.sleep(3.0)  # the operator's router dials the robot's (retry period 1 s)
                for name, size, rate in CASES:
                    count = args.count if size < 10_000 else max(20, args.count // 10)
                    for where, ns in (("same host", hosts.robot), ("cross host", hosts.operator)):
                        rtts = measure(hosts, deploy, logs, ns, size, rate, count)
                        stats = percentiles_us(rtts)
                        figures[f"{link} {name} {where}"] = {
                            "payload_bytes": size,
                            "rate_hz": rate,
                            "sent": count,
                            **stats,
                        }
                        rows.append(
                            [link, name, where, str(size), f"{len(rtts)}/{count}"]
                            + [f"{stats[p]:.0f}" for p in ("p50_us", "p99_us")]
                            + [f"{stats['p50_us'] / 2:.0f}"]
                        )
            finally:
                for r in routers:
                    r.stop(10)
    print(table(rows, ["link", "payload", "where", "bytes", "answered", "rtt p50 us", "rtt p99 us", "one way p50 us"]))
    for link in ("tls+acl", "tcp"):
        for name, _, _ in CASES:
            same, cross = figures[f"{link} {name} same host"], figures[f"{link} {name} cross host"]
            figures[f"{link} {name} extra one way p50 us"] = (cross["p50_us"] - same["p50_us"]) / 2  # type: ignore[operator]
    if args.json:
        write_json(figures, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
