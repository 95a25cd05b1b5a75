"""Joint velocity and acceleration limits, the same for the human-like controller and the baseline.

A command stream passes through :class:`RateLimiter`, which moves towards each new target no
faster than ``velocity_radps`` and changes its speed no faster than ``acceleration_radps2`` per
second. The limits are per limb (eyes saccade at several hundred degrees a second; the torso does
not) and never per style, so neither controller gains by a looser limit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from schemas.robot import LimbGroup


@dataclass(frozen=True)
class JointRateLimits:
    """``velocity_radps`` [rad/s] and ``acceleration_radps2`` [rad/s²], for every joint of a limb."""

    velocity_radps: float
    acceleration_radps2: float

    def __post_init__(self) -> None:
        if not (self.velocity_radps > 0 and self.acceleration_radps2 > 0):
            raise ValueError(
                f"rate limits must be positive, got {self.velocity_radps} rad/s and {self.acceleration_radps2} rad/s²"
            )


RATE_LIMITS: dict[LimbGroup, JointRateLimits] = {
    "eyes": JointRateLimits(velocity_radps=15.0, acceleration_radps2=3000.0),
    "head": JointRateLimits(velocity_radps=6.0, acceleration_radps2=600.0),
    "torso": JointRateLimits(velocity_radps=3.0, acceleration_radps2=300.0),
    "right_arm": JointRateLimits(velocity_radps=6.0, acceleration_radps2=600.0),
}
"""Limits per limb on the joints' *reference* motion (what the joint is to do), applied to each plan
before the servo-lag compensation (:func:`limit_path`); the compensated commands then pass a
safety clamp :data:`COMMAND_LIMIT_FACTOR` times looser (the lead adds the reference's velocity and
acceleration, so a command legitimately moves faster than its joint)."""

COMMAND_LIMIT_FACTOR = 10.0


class RateLimiter:
    """Rate-limits a command vector (k,) [rad] sampled every ``period_s`` [s]: a target reachable
    within the limits is passed through exactly; a jump is followed at the limits (it may overshoot
    a little, so the controllers never send one: they blend into a goal by minimum jerk)."""

    def __init__(self, limits: JointRateLimits, period_s: float) -> None:
        self.limits = limits
        self.period_s = period_s
        self._position: np.ndarray | None = None
        self._velocity: np.ndarray | None = None

    def reset(self, position_rad: np.ndarray) -> None:
        """Start from rest at ``position_rad`` (k,)."""
        self._position = np.asarray(position_rad, float).copy()
        self._velocity = np.zeros_like(self._position)

    @property
    def position(self) -> np.ndarray | None:
        return None if self._position is None else self._position.copy()

    def step(self, target_rad: np.ndarray) -> np.ndarray:
        """The next command (k,) [rad] towards ``target_rad`` (k,) within the limits."""
        target = np.asarray(target_rad, float)
        if self._position is None or self._velocity is None:
            self.reset(target)
            return target.copy()
        dt, v_max, a_max = self.period_s, self.limits.velocity_radps, self.limits.acceleration_radps2
        wanted = (target - self._position) / dt
        velocity = self._velocity + np.clip(wanted - self._velocity, -a_max * dt, a_max * dt)
        velocity = np.clip(velocity, -v_max, v_max)
        self._position = self._position + velocity * dt
        self._velocity = velocity
        return self._position.copy()


def limit_path(reference_rad: np.ndarray, limits: JointRateLimits, period_s: float) -> np.ndarray:
    """A reference path (n, k) [rad] sampled every ``period_s`` [s] within ``limits``, from its first sample."""
    ref = np.asarray(reference_rad, float)
    limiter = RateLimiter(limits, period_s)
    limiter.reset(ref[0])
    return np.array([limiter.step(q) for q in ref])


def within_rate_limits(path_rad: np.ndarray, limits: JointRateLimits, period_s: float) -> bool:
    """Whether :func:`limit_path` would pass ``path_rad`` (n, k) [rad] through unchanged: every
    sample-to-sample velocity within the limit and every change of it (from rest at the first
    sample) within the acceleration's, checked at once instead of sample by sample."""
    velocity = np.diff(np.asarray(path_rad, float), axis=0) / period_s
    change = np.diff(velocity, axis=0, prepend=np.zeros((1, velocity.shape[1])))
    return bool(
        np.all(np.abs(velocity) <= limits.velocity_radps)
        and np.all(np.abs(change) <= limits.acceleration_radps2 * period_s)
    )
