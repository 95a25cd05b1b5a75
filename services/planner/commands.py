"""The base velocity command of the nonholonomic model (seed 001, eq. 2) and its bounds."""

from __future__ import annotations

import math
from dataclasses import dataclass

MAX_LINEAR_MPS = 0.1
"""v_m of seed 001: the walk's forward speed bound [m/s]."""
MAX_ANGULAR_RPS = 0.15
"""ω_m of seed 001: the walk's yaw-rate bound [rad/s]."""


@dataclass(frozen=True)
class BaseCommand:
    """``v_mps`` forward along the robot's x [m/s], ``w_rps`` yaw rate about z [rad/s] (+ left)."""

    v_mps: float
    w_rps: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.v_mps) and math.isfinite(self.w_rps)):
            raise ValueError(f"BaseCommand needs finite v [m/s] and w [rad/s], got {self.v_mps}, {self.w_rps}")

    @property
    def is_stop(self) -> bool:
        return self.v_mps == 0.0 and self.w_rps == 0.0


STOP = BaseCommand(0.0, 0.0)


@dataclass(frozen=True)
class VelocityLimits:
    """V_M ∈ [0, v_m] × [−ω_m, ω_m] (seed 001, eq. 2): ``max_linear_mps`` v_m [m/s],
    ``max_angular_rps`` ω_m [rad/s]. The walk never goes backwards."""

    max_linear_mps: float = MAX_LINEAR_MPS
    max_angular_rps: float = MAX_ANGULAR_RPS

    def __post_init__(self) -> None:
        if not (self.max_linear_mps > 0 and self.max_angular_rps > 0):
            raise ValueError(
                f"velocity limits must be > 0, got v_m={self.max_linear_mps} m/s, ω_m={self.max_angular_rps} rad/s"
            )


def clamp(cmd: BaseCommand, limits: VelocityLimits | None = None) -> BaseCommand:
    """``cmd`` with v clipped to [0, v_m] and ω to [−ω_m, ω_m]."""
    lim = limits or VelocityLimits()
    v = min(max(cmd.v_mps, 0.0), lim.max_linear_mps)
    w = min(max(cmd.w_rps, -lim.max_angular_rps), lim.max_angular_rps)
    return BaseCommand(v, w)
