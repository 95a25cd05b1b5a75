"""Servo-lag compensation: a first-order servo with a delay follows the reference when commanded
with the lead, and lags when commanded with the reference itself; rate limits pass smooth
references through and bound jumps."""

from __future__ import annotations

import numpy as np
import pytest

from services.limbs.rate_limits import RATE_LIMITS, JointRateLimits, RateLimiter, limit_path, within_rate_limits
from services.limbs.servo_lead import lead_compensated, servo_time_constants_s
from services.motion.minimum_jerk import minimum_jerk_path

DT = 0.005


def _first_order_servo(commands: np.ndarray, tau_s: float, delay_ticks: int, substeps: int = 50) -> np.ndarray:
    """Joint response (n,) of ``tau q' + q = q*`` to commands (n,) held for a tick each, applied
    ``delay_ticks`` late, integrated finely."""
    q, out = float(commands[0]), []
    h = DT / substeps
    for i in range(len(commands)):
        out.append(q)
        target = commands[max(i - delay_ticks, 0)]
        for _ in range(substeps):
            q += h * (target - q) / tau_s
    return np.array(out)


def test_lead_removes_the_lag_of_a_first_order_servo() -> None:
    t = np.arange(0, 1.5, DT)
    reference = minimum_jerk_path(np.array([0.0]), np.array([0.5]), t, 1.0)
    tau = 0.05
    # the command at tick k is held over the tick after it: on average half a tick late
    lagging = _first_order_servo(reference[:, 0], tau, delay_ticks=0)
    commands = lead_compensated(reference, DT, np.array([tau]), delay_s=DT / 2)[:, 0]
    leading = _first_order_servo(commands, tau, delay_ticks=0)
    err_plain = np.abs(lagging - reference[:, 0]).max()
    err_lead = np.abs(leading - reference[:, 0]).max()
    assert err_lead < err_plain / 10, (err_lead, err_plain)
    assert err_lead < 5e-4


def test_lead_of_a_resting_reference_is_the_reference() -> None:
    reference = np.tile([0.1, -0.2, 0.3], (50, 1))
    np.testing.assert_allclose(lead_compensated(reference, DT, np.array([0.05, 0.04, 0.02]), DT), reference)


def test_time_constants_are_the_servos_kv_over_kp() -> None:
    np.testing.assert_allclose(servo_time_constants_s(("neck_yaw", "torso_pitch", "eyes_tilt")), [0.03, 0.01875, 0.02])


def test_lead_refuses_bad_shapes() -> None:
    with pytest.raises(ValueError, match=r"shape \(n >= 2, k\)"):
        lead_compensated(np.zeros(5), DT, np.zeros(1), DT)
    with pytest.raises(ValueError, match="one non-negative time constant per joint"):
        lead_compensated(np.zeros((5, 2)), DT, np.zeros(3), DT)


def test_rate_limiter_passes_a_smooth_reference_and_bounds_a_jump() -> None:
    limits = JointRateLimits(velocity_radps=2.0, acceleration_radps2=30.0)
    t = np.arange(0, 1.2, DT)
    smooth = minimum_jerk_path(np.zeros(2), np.array([0.6, -0.4]), t, 1.0)  # peak 1.1 rad/s, 5.8 rad/s²
    limiter = RateLimiter(limits, DT)
    passed = np.array([limiter.step(q) for q in smooth])
    np.testing.assert_allclose(passed, smooth, atol=1e-12)
    limiter.reset(np.zeros(1))
    jumped = np.array([limiter.step(np.array([1.0])) for _ in range(200)])[:, 0]
    velocity = np.diff(np.concatenate([[0.0], jumped])) / DT
    assert np.abs(velocity).max() <= limits.velocity_radps + 1e-9
    assert np.abs(np.diff(np.concatenate([[0.0], velocity]))).max() / DT <= limits.acceleration_radps2 + 1e-6
    assert abs(jumped[-1] - 1.0) < 1e-3


def test_rate_limits_must_be_positive() -> None:
    with pytest.raises(ValueError, match="rate limits must be positive"):
        JointRateLimits(velocity_radps=0.0, acceleration_radps2=1.0)


def test_the_quick_rate_limit_check_agrees_with_the_limiter() -> None:
    t = np.arange(300)[:, None] * 0.005
    smooth = 0.3 * (1 - np.cos(2 * t)) * np.array([[1.0, -0.5, 0.2]])
    limits = RATE_LIMITS["torso"]
    assert within_rate_limits(smooth, limits, 0.005)
    np.testing.assert_allclose(limit_path(smooth, limits, 0.005), smooth, rtol=0, atol=1e-12)
    jump = smooth.copy()
    jump[150:] += 0.2
    assert not within_rate_limits(jump, limits, 0.005)
    assert not np.array_equal(limit_path(jump, limits, 0.005), jump)
