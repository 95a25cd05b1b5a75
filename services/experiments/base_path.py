"""A scripted base path of holds, turns on the spot and straight walks, as unicycle commands on
sim time (pure): what ``surrogate experiment vision`` drives the planar base along."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Segment:
    """``duration_s`` [s] of constant ``linear_mps`` [m/s] and ``angular_radps`` [rad/s] (yaw, z up)."""

    duration_s: float
    linear_mps: float = 0.0
    angular_radps: float = 0.0


def segments_for(
    moves: list[tuple[str, float]], speed_mps: float, turn_radps: float, settle_s: float = 0.5
) -> list[Segment]:
    """``moves``: ``("hold", seconds)``, ``("walk", metres)``, ``("turn", radians, + left)``; a
    ``settle_s`` hold after each walk and turn lets the base come to rest."""
    if speed_mps <= 0 or turn_radps <= 0:
        raise ValueError(f"speed and turn rate must be > 0, got {speed_mps} m/s and {turn_radps} rad/s")
    out = []
    for kind, amount in moves:
        if kind == "hold":
            out.append(Segment(amount))
            continue
        if kind == "walk":
            out.append(Segment(abs(amount) / speed_mps, math.copysign(speed_mps, amount)))
        elif kind == "turn":
            out.append(Segment(abs(amount) / turn_radps, 0.0, math.copysign(turn_radps, amount)))
        else:
            raise ValueError(f"unknown move {kind!r}: use 'hold', 'walk' or 'turn'")
        out.append(Segment(settle_s))
    return out


def command_at(segments: list[Segment], t_s: float) -> tuple[float, float]:
    """``(v [m/s], ω [rad/s])`` at ``t_s`` [s] after the start; ``(0, 0)`` before and after."""
    if t_s < 0:
        return 0.0, 0.0
    elapsed = 0.0
    for segment in segments:
        if t_s < elapsed + segment.duration_s:
            return segment.linear_mps, segment.angular_radps
        elapsed += segment.duration_s
    return 0.0, 0.0


def total_duration_s(segments: list[Segment]) -> float:
    return sum(s.duration_s for s in segments)


def walked_m(segments: list[Segment]) -> float:
    """Distance the path walks [m] (as commanded)."""
    return sum(abs(s.linear_mps) * s.duration_s for s in segments)
