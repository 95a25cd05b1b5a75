"""Two Linux network namespaces joined by a veth pair: a robot host and an operator host on one
machine, each with its own loopback, so each runs its own router on ``127.0.0.1:7447``.

Needs root (``ip netns add``). ``link_down`` / ``link_up`` cut and heal the cable. Only the
standard library: this module runs ``ip`` and nothing else.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from dataclasses import dataclass


class NetnsError(RuntimeError):
    """Namespaces cannot be made here (not root, no ``ip``) or an ``ip`` command failed."""


def why_not_available() -> str | None:
    """``None`` if namespaces can be made, else the reason (for ``pytest.skip``)."""
    if shutil.which("ip") is None:
        return "the ip command (iproute2) is not installed"
    if os.geteuid() != 0:
        return "network namespaces need root (ip netns add); CI runs as root"
    return None


def _ip(*args: str) -> None:
    result = subprocess.run(["ip", *args], capture_output=True, text=True)
    if result.returncode != 0:
        raise NetnsError(f"ip {' '.join(args)} failed ({result.returncode}): {result.stderr.strip()}")


@dataclass(frozen=True)
class TwoHosts:
    """Namespaces ``<tag>_robot`` and ``<tag>_oper`` with addresses ``10.<subnet>.0.1/24`` (robot)
    and ``.2`` (operator) on a veth pair; the cable is the robot side's interface."""

    tag: str
    subnet: int = 213

    @property
    def robot(self) -> str:
        return f"{self.tag}_robot"

    @property
    def operator(self) -> str:
        return f"{self.tag}_oper"

    @property
    def robot_address(self) -> str:
        return f"10.{self.subnet}.0.1"

    @property
    def operator_address(self) -> str:
        return f"10.{self.subnet}.0.2"

    @property
    def robot_interface(self) -> str:
        return f"{self.tag[:10]}_r"  # interface names hold at most 15 characters

    @property
    def operator_interface(self) -> str:
        return f"{self.tag[:10]}_o"

    def exec_prefix(self, namespace: str) -> list[str]:
        """``ip netns exec NS`` to prepend to a command that runs on that host."""
        return ["ip", "netns", "exec", namespace]

    def create(self) -> TwoHosts:
        reason = why_not_available()
        if reason is not None:
            raise NetnsError(reason)
        self.destroy()  # leftovers of an interrupted run
        try:
            for ns in (self.robot, self.operator):
                _ip("netns", "add", ns)
                _ip("-n", ns, "link", "set", "lo", "up")
            _ip("link", "add", self.robot_interface, "type", "veth", "peer", "name", self.operator_interface)
            for ns, dev, address in (
                (self.robot, self.robot_interface, self.robot_address),
                (self.operator, self.operator_interface, self.operator_address),
            ):
                _ip("link", "set", dev, "netns", ns)
                _ip("-n", ns, "addr", "add", f"{address}/24", "dev", dev)
                _ip("-n", ns, "link", "set", dev, "up")
        except NetnsError:
            self.destroy()
            raise
        return self

    def link_down(self) -> None:
        """Cut the cable (the robot's end goes down; the operator's loses its carrier)."""
        _ip("-n", self.robot, "link", "set", self.robot_interface, "down")

    def link_up(self) -> None:
        _ip("-n", self.robot, "link", "set", self.robot_interface, "up")

    def destroy(self) -> None:
        """Delete both namespaces (which deletes the veth pair); safe to call twice."""
        for ns in (self.robot, self.operator):
            subprocess.run(["ip", "netns", "delete", ns], capture_output=True)

    def __enter__(self) -> TwoHosts:
        return self.create()

    def __exit__(self, *exc: object) -> None:
        self.destroy()
