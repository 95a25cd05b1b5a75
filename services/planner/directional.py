"""Directional navigation (seed 001, section IV-A.1, eq. 3): four fixed commands the user selects.

``forward`` = [v*, 0], ``left`` = [0, ω*], ``right`` = [0, −ω*], ``stop`` = [0, 0], with the
paper's v* = 0.1 m/s and ω* = 0.15 rad/s (equal to the bounds v_m, ω_m).
"""

from __future__ import annotations

from typing import Literal, get_args

from services.planner.commands import BaseCommand, VelocityLimits, clamp

__all__ = [
    "DIRECTIONAL_V_MPS",
    "DIRECTIONAL_W_RPS",
    "DIRECTIONS",
    "BaseCommand",
    "Direction",
    "VelocityLimits",
    "clamp",
    "directional_command",
]

DIRECTIONAL_V_MPS = 0.1
"""v* [m/s]."""
DIRECTIONAL_W_RPS = 0.15
"""ω* [rad/s]."""

Direction = Literal["forward", "left", "right", "stop"]
DIRECTIONS: tuple[str, ...] = get_args(Direction)


def directional_command(direction: Direction, limits: VelocityLimits | None = None) -> BaseCommand:
    """The fixed command of ``direction`` (eq. 3), within ``limits``."""
    table = {
        "forward": BaseCommand(DIRECTIONAL_V_MPS, 0.0),
        "left": BaseCommand(0.0, DIRECTIONAL_W_RPS),
        "right": BaseCommand(0.0, -DIRECTIONAL_W_RPS),
        "stop": BaseCommand(0.0, 0.0),
    }
    if direction not in table:
        raise ValueError(f"unknown direction {direction!r}; choose one of {list(DIRECTIONS)}")
    return clamp(table[direction], limits)
