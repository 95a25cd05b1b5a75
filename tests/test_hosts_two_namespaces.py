"""The stack split over two hosts for real: two Linux network namespaces joined by a veth pair,
each with its own router, linked by mutual TLS, with access control. The robot host runs the
router, the sim and the camera (and a witness recorder of what it published); the operator host
runs the router, the recorder, ui, eeg, ssvep and the user.

Shown: every key published on either host reaches the operator's recorder; a 5 s cut of the
cable heals without a restart; a client without a certificate cannot join the TLS link between
the routers (one with the deployment's certificate can); the messages lost in the cut are exactly the sequence numbers
missing from the operator's recording (counted against the robot's witness recording), and
nothing was lost before the cut on lossless keys."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from schemas.registry import QueuePolicy, topic_for_key
from services.acl.deployment import TLS_PORT, Host, generate
from services.hosts.crossing import compare, one_way_latency_ns, read_keys, read_summary
from services.hosts.netns import TwoHosts, why_not_available
from services.hosts.stacks import REPO, host_env, start_on

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(why_not_available() is not None, reason=str(why_not_available())),
    pytest.mark.timeout(400),
]
ROBOT_KEYS = {"sim/clock", "sim/joint_states", "sim/state", "sim/camera/rgb", "sim/camera/depth", "sim/odom"}
OPERATOR_KEYS = {"bci/eeg", "bci/scores", "ui/stimuli", "ui/view", "user/attention"}
STEADY_S = 12.0
CUT_S = 5.0
AFTER_S = 15.0


JOIN = """
import sys
from pathlib import Path
from services.bus import open_bus
from services.bus_api import BusError
from services.config import BusConfig
try:
    open_bus(BusConfig(connect=(sys.argv[1],), config_file=Path(sys.argv[2]), wait_for_router_s=3.0)).close()
except BusError as exc:
    print(exc)
    sys.exit(3)
"""


def join_link(hosts: TwoHosts, deploy: Path, tmp: Path, certificate: str) -> subprocess.CompletedProcess[str]:
    """From the operator host, a client dials the robot router's TLS port with the operator's
    recorder credentials and the CA, ``with`` or ``without`` a certificate of its own."""
    tls = {"root_ca_certificate": str(deploy / "operator/tls/ca.pem")}
    if certificate == "with":
        tls |= {
            "enable_mtls": True,
            "connect_certificate": str(deploy / "operator/tls/router_operator.pem"),
            "connect_private_key": str(deploy / "operator/tls/router_operator.key"),
        }
    config = json.loads((deploy / "operator/clients/recorder.json5").read_text())
    config["transport"]["link"] = {"tls": tls}
    path = tmp / f"join_{certificate}.json5"
    path.write_text(json.dumps(config))
    argv = [
        *hosts.exec_prefix(hosts.operator),
        sys.executable,
        "-c",
        JOIN,
        f"tls/{hosts.robot_address}:{TLS_PORT}",
        str(path),
    ]
    return subprocess.run(argv, cwd=REPO, capture_output=True, text=True, timeout=30)


def test_every_key_crosses_and_a_cut_link_heals_with_the_loss_counted(tmp_path: Path) -> None:
    hosts = TwoHosts(f"srg{os.getpid() % 100000}")
    deploy = tmp_path / "deploy"
    generate(deploy, [Host("robot", (hosts.robot_address,)), Host("operator", (hosts.operator_address,))])
    robot_file, operator_file = tmp_path / "robot.mcap", tmp_path / "operator.mcap"
    extra = {"SURROGATE_CAMERA_HZ": "5"}  # two shared cores: a lighter camera keeps the sim near real time
    with hosts:
        robot = start_on(
            hosts, hosts.robot, "robot", ["up", "compose/robot.yaml"], host_env(deploy, "robot", extra), tmp_path
        )
        witness = operator = None
        try:
            robot.wait_for_line("router ready", 30)
            witness_env = host_env(
                deploy, "robot", {"SURROGATE_ZENOH_CONFIG": str(deploy / "robot/clients/recorder.json5")}
            )
            witness = start_on(
                hosts, hosts.robot, "witness", ["record", "--out", str(robot_file)], witness_env, tmp_path
            )
            robot.wait_for_line("services ready", 120)
            operator = start_on(
                hosts,
                hosts.operator,
                "operator",
                ["up", "compose/operator.yaml"],
                host_env(deploy, "operator", {"SURROGATE_RECORDING": str(operator_file)}),
                tmp_path,
            )
            operator.wait_for_line("services ready", 120)
            t_steady = time.monotonic()
            joins = {name: join_link(hosts, deploy, tmp_path, name) for name in ("without", "with")}
            time.sleep(max(0.0, STEADY_S - (time.monotonic() - t_steady)))
            cut_start_ns = time.time_ns()
            hosts.link_down()
            time.sleep(CUT_S)
            hosts.link_up()
            cut_end_ns = time.time_ns()
            time.sleep(AFTER_S)
        finally:
            for process in (operator, witness, robot):
                if process is not None:
                    process.stop()
    assert joins["without"].returncode == 3, f"a client without a certificate joined: {joins['without']}"
    assert joins["with"].returncode == 0, f"a client with the deployment's certificate did not join: {joins['with']}"
    for process in (robot, operator):
        restarts = [line for line in process.lines if "restart" in line.lower() or "exited" in line.lower()]
        assert not restarts, f"{process.name} restarted a service: {restarts}"

    sent, got = read_keys(robot_file), read_keys(operator_file)
    missing_keys = sorted(set(sent) - set(got))
    assert not missing_keys, f"keys the robot host saw that never reached the operator's recorder: {missing_keys}"
    names = {topic_for_key(k).name for k in got if not k.endswith("/_invalid")}
    assert names >= ROBOT_KEYS | OPERATOR_KEYS, (
        f"not recorded on the operator host: {(ROBOT_KEYS | OPERATOR_KEYS) - names}"
    )
    crossed_back = {topic_for_key(k).name for k in sent}
    assert crossed_back >= OPERATOR_KEYS, f"operator keys not seen on the robot host: {OPERATOR_KEYS - crossed_back}"

    summary = read_summary(operator_file)
    assert summary.get("complete") == "true", summary
    assert int(summary["dropped"]) == 0, f"the operator's recorder dropped messages itself: {summary}"
    per_key = json.loads(summary["per_key"])
    assert {k: got[k].count for k in got} == {k: per_key[k] for k in got}, "the recorder's counts differ from its file"

    window = (cut_start_ns - 1_000_000_000, cut_end_ns + 2_000_000_000)
    fast = [k for k in sent if topic_for_key(k).rate_hz is not None and (topic_for_key(k).rate_hz or 0) >= 50]
    crossings = compare(sent, got, fast, window)
    print("\nkey: expected / received / gaps (operator alone) / lost on the link / of them in the cut")
    for c in crossings:
        print(f"  {c.key}: {c.expected} / {c.received} / {c.gaps} / {c.lost_on_link} / {c.lost_in_window}")
        rate = topic_for_key(c.key).rate_hz or 0.0
        assert c.gaps >= c.lost_on_link, f"{c.key}: a message lost on the link does not show as a sequence gap"
        assert c.lost_in_window >= 0.5 * rate * CUT_S, f"{c.key}: the 5 s cut lost only {c.lost_in_window}"
        outside = c.lost_on_link - c.lost_in_window
        assert outside <= 0.05 * c.expected, f"{c.key}: {outside} lost on the link outside the cut"

    for key in got:
        name = topic_for_key(key).name
        if topic_for_key(key).policy is QueuePolicy.LOSSLESS and name in OPERATOR_KEYS and key in sent:
            far = set(sent[key].sequences)
            near = [q for q in got[key].sequences if min(far) <= q <= max(far)]
            assert set(near) <= far, f"{key} (lossless) lost messages crossing to the robot"

    print("extra one-way latency of crossing (operator's receive time minus the robot's), outside the cut:")
    for name in ("sim/clock", "sim/camera/rgb", "bci/eeg"):
        key = next(k for k in got if topic_for_key(k).name == name)
        near, far = (sent, got) if name.startswith("sim/") else (got, sent)
        delta = one_way_latency_ns(near[key], far[key], window)
        print(f"  {name}: p50 {np.percentile(delta, 50) / 1e3:.0f} us, p99 {np.percentile(delta, 99) / 1e3:.0f} us")

    tail_ns = cut_end_ns + 5_000_000_000
    clock = next(k for k in got if k.endswith("/sim/clock"))
    after_near = sum(1 for t in sent[clock].log_ns if t > tail_ns)
    after_far = sum(1 for t in got[clock].log_ns if t > tail_ns)
    assert after_near > 0 and after_far >= 0.8 * after_near, (
        f"the link did not heal: sim/clock after the cut {after_far} on the operator, {after_near} on the robot"
    )
    late = {topic_for_key(k).name for k, r in got.items() if max(r.log_ns) > tail_ns}
    assert late >= ROBOT_KEYS | OPERATOR_KEYS, f"keys that did not come back: {(ROBOT_KEYS | OPERATOR_KEYS) - late}"
