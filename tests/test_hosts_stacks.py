"""The two-host stack files: valid, split as documented, and refusing to start without a
generated deployment (rather than starting services without credentials)."""

from __future__ import annotations

import os
import subprocess

from conftest import REPO, free_port, surrogate_command

from services.supervisor.stack import load_stack


def test_the_robot_and_operator_stacks_split_the_demo_services_between_them() -> None:
    robot, operator = (load_stack(REPO / "compose" / f"{h}.yaml") for h in ("robot", "operator"))
    assert set(robot.services) == {"router", "sim", "camera"}
    assert set(operator.services) == {"router", "recorder", "ui", "eeg", "ssvep", "user"}
    for stack in (robot, operator):
        for name, spec in stack.services.items():
            if name != "router":
                assert spec.env["SURROGATE_ZENOH_CONFIG"] == f"${{SURROGATE_CREDENTIALS}}/{name}.json5", name


def test_a_secured_stack_without_its_deployment_stops_before_starting_anything() -> None:
    env = {k: v for k, v in os.environ.items() if k not in ("SURROGATE_ROUTER_CONFIG", "SURROGATE_CREDENTIALS")}
    result = subprocess.run(
        surrogate_command("up", "compose/robot.yaml", "--connect", f"tcp/127.0.0.1:{free_port()}", "--colour", "never"),
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode != 0
    assert "${SURROGATE_ROUTER_CONFIG} is not set" in result.stdout + result.stderr
