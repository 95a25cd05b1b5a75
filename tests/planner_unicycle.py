"""Exact unicycle integration of a planar base under a controller, for the planner's tests."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from services.planner.commands import BaseCommand
from services.planner.geometry import Pose2D, wrap_angle


def advance(pose: Pose2D, cmd: BaseCommand, dt_s: float) -> Pose2D:
    """The pose after ``dt_s`` [s] of constant ``cmd`` (exact arc of the unicycle)."""
    v, w = cmd.v_mps, cmd.w_rps
    if abs(w) < 1e-12:
        return Pose2D(pose.x + v * dt_s * math.cos(pose.theta), pose.y + v * dt_s * math.sin(pose.theta), pose.theta)
    theta = pose.theta + w * dt_s
    return Pose2D(
        pose.x + v / w * (math.sin(theta) - math.sin(pose.theta)),
        pose.y - v / w * (math.cos(theta) - math.cos(pose.theta)),
        wrap_angle(theta),
    )


@dataclass
class Run:
    poses: list[Pose2D]
    commands: list[BaseCommand]
    records: list  # whatever the controller returned each tick


def simulate(
    start: Pose2D, controller: Callable[[Pose2D], tuple[BaseCommand, object, bool]], dt_s: float, max_time_s: float
) -> Run:
    """Drive ``start`` with ``controller(pose) -> (command, record, done)`` held for ``dt_s`` [s] each tick."""
    pose, run = start, Run([start], [], [])
    for _ in range(int(max_time_s / dt_s)):
        cmd, record, done = controller(pose)
        run.records.append(record)
        if done:
            break
        run.commands.append(cmd)
        pose = advance(pose, cmd, dt_s)
        run.poses.append(pose)
    return run
