"""Access control in a real router, from the generated config: the rightful publisher's command
moves the robot, a rogue client's (other credentials, or none) never reaches the sim and the router
logs the refusal; a client without a certificate cannot join the TLS link between routers."""

from __future__ import annotations

import json
import os
import re
import subprocess
import time
from pathlib import Path

import pytest
from acl_stack import acl_router, bus_config, client_config
from conftest import REPO, surrogate_command

from schemas.base import Header
from schemas.bci import Intent
from schemas.robot import BaseVelocity, Odometry
from services.acl.deployment import Host, generate
from services.bus import open_bus
from services.bus_api import BusError

pytestmark = pytest.mark.skipif(
    subprocess.run(["which", "openssl"], capture_output=True).returncode != 0, reason="needs openssl"
)


def wait_for(predicate, timeout_s: float, what: str) -> None:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


def test_an_unknown_client_or_a_wrong_password_cannot_open_a_session(tmp_path: Path) -> None:
    generate(tmp_path / "deploy", services=["sim", "walking"])
    local = tmp_path / "deploy" / "local"
    stolen = json.loads((local / "clients" / "walking.json5").read_text())
    stolen["transport"]["auth"]["usrpwd"]["password"] = "guessed"
    wrong = tmp_path / "wrong.json5"
    wrong.write_text(json.dumps(stolen))
    with acl_router(local / "router.json5", tmp_path / "router.log") as endpoint:
        for config in (None, wrong):
            with pytest.raises(BusError, match=r"could not open a Zenoh session|no Zenoh router reachable"):
                open_bus(bus_config(endpoint, config, wait_s=1.0))
        with open_bus(bus_config(endpoint, local / "clients" / "walking.json5")):
            pass  # the rightful credentials open a session


@pytest.mark.slow
def test_a_rogue_command_never_reaches_the_sim_and_the_rightful_one_does(tmp_path: Path) -> None:
    generate(tmp_path / "deploy")
    local = tmp_path / "deploy" / "local"
    clients = local / "clients"
    log = tmp_path / "router.log"
    with acl_router(local / "router.json5", log) as endpoint:
        env = {
            **os.environ,
            "SURROGATE_CONNECT": endpoint,
            "SURROGATE_ZENOH_CONFIG": str(clients / "sim.json5"),
            "SURROGATE_LOG": "WARNING",
            "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"),
        }
        sim = subprocess.Popen(surrogate_command("sim", "--rtf", "1.0", "--base-mode", "planar"), cwd=REPO, env=env)
        try:
            with (
                open_bus(bus_config(endpoint, clients / "recorder.json5")) as observer,
                open_bus(bus_config(endpoint, clients / "ui.json5")) as rogue,
                open_bus(bus_config(endpoint, clients / "planner.json5")) as planner,
                open_bus(bus_config(endpoint, clients / "walking.json5")) as walking,
            ):
                odometry: list[Odometry] = []
                intents: list[Intent] = []
                observer.subscribe("sim/odom", callback=lambda item: odometry.append(item.message))  # type: ignore[arg-type]
                observer.subscribe("bci/intent", callback=lambda item: intents.append(item.message))  # type: ignore[arg-type]
                wait_for(lambda: len(odometry) > 10, 60.0, "the sim's odometry")

                def drive(bus, v: float, seconds: float) -> None:  # type: ignore[no-untyped-def]
                    pub = bus.publisher("cmd/base_velocity")
                    end = time.monotonic() + seconds
                    seq = 0
                    while time.monotonic() < end:
                        pub.publish(BaseVelocity(header=Header(stamp_ns=0, seq=seq), linear_mps=v, angular_radps=0.0))
                        seq += 1
                        time.sleep(0.05)

                start = odometry[-1].pose.position
                drive(rogue, 0.1, 1.5)  # 0.1 m/s: the sim's speed limit
                drive(planner, 0.1, 0.5)  # the planner asks the walking controller (planner/base_velocity)
                rogue.publisher("bci/intent").publish(
                    Intent(
                        header=Header(stamp_ns=0),
                        set_id=0,
                        stimulus_id="forward",
                        frequency_hz=8.0,
                        kind="direction",
                        target="forward",
                        confidence=1.0,
                    )
                )
                time.sleep(0.5)
                after_rogue = odometry[-1].pose.position
                assert abs(after_rogue.x - start.x) < 1e-3 and abs(after_rogue.y - start.y) < 1e-3, (
                    f"the base moved on a rogue command: {start} -> {after_rogue}"
                )
                assert intents == [], "a rogue intent reached a subscriber"
                drive(walking, 0.1, 1.5)
                drive(walking, 0.0, 0.2)
                time.sleep(0.3)
                moved = odometry[-1].pose.position
                assert abs(moved.x - after_rogue.x) + abs(moved.y - after_rogue.y) > 0.08, (
                    f"the rightful command did not move the base: {after_rogue} -> {moved}"
                )
        finally:
            sim.terminate()
            sim.wait(timeout=20)
    text = log.read_text()
    assert re.search(r"Username\(ui\).*unauthorized to Put \(ingress\) on surrogate/cmd/base_velocity", text)
    assert re.search(r"Username\(ui\).*unauthorized to Put \(ingress\) on surrogate/bci/intent", text)
    assert re.search(r"Username\(planner\).*unauthorized to Put \(ingress\) on surrogate/cmd/base_velocity", text)
    assert not re.search(r"Username\(walking\).*unauthorized to Put \(ingress\) on surrogate/cmd/base_velocity", text)


def test_a_client_without_a_certificate_cannot_join_the_link_between_routers(tmp_path: Path) -> None:
    from conftest import free_port

    tls_port = free_port()
    generate(tmp_path / "deploy", [Host("robot", ("127.0.0.1",)), Host("operator", ("127.0.0.1",))], tls_port=tls_port)
    robot, operator = tmp_path / "deploy" / "robot", tmp_path / "deploy" / "operator"
    link = f"tls/127.0.0.1:{tls_port}"
    ca = str(robot / "tls" / "ca.pem")
    creds = operator / "clients" / "recorder.json5"
    no_cert = client_config(tmp_path, "no_cert", creds, {"root_ca_certificate": ca})
    with_cert = client_config(
        tmp_path,
        "with_cert",
        creds,
        {
            "root_ca_certificate": ca,
            "enable_mtls": "true",
            "connect_certificate": str(operator / "tls" / "router_operator.pem"),
            "connect_private_key": str(operator / "tls" / "router_operator.key"),
        },
    )
    text = json.loads(with_cert.read_text())
    text["transport"]["link"]["tls"]["enable_mtls"] = True
    with_cert.write_text(json.dumps(text))
    with acl_router(robot / "router.json5", tmp_path / "router.log", link):
        with pytest.raises(BusError):
            open_bus(bus_config(link, no_cert, wait_s=1.0))
        with open_bus(bus_config(link, with_cert)):
            pass  # a certificate signed by the deployment's CA joins
    assert "peer sent no certificates" in (tmp_path / "router.log").read_text()


def test_a_router_config_without_listen_flags_keeps_its_own_endpoints(tmp_path: Path) -> None:
    """A generated config listens on loopback and on the TLS port: ``--config`` alone must open both
    (``--listen`` used to be filled with the default and replaced them)."""
    from conftest import free_port, wait_for_port

    ports = free_port(), free_port()
    config = tmp_path / "router.json5"
    config.write_text(json.dumps({"mode": "router", "listen": {"endpoints": [f"tcp/127.0.0.1:{p}" for p in ports]}}))
    proc = subprocess.Popen(surrogate_command("router", "--config", str(config)), cwd=REPO)
    try:
        for port in ports:
            wait_for_port(port, timeout=10)
    finally:
        proc.terminate()
        proc.wait(timeout=10)
