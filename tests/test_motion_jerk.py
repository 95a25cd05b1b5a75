"""Table I's jerk measure on signals whose jerk is known in closed form, and its companions."""

from __future__ import annotations

import numpy as np
import pytest

from services.motion.jerk import (
    jerk_cost,
    log_dimensionless_jerk,
    log_jerk_ratio,
    relative_jerk_error,
    rms_angle_error,
    savgol_window_samples,
    spectral_arc_length,
)


def _quintic(amplitude: float, duration_s: float, rate_hz: float) -> np.ndarray:
    s = np.arange(0.0, duration_s + 1e-9, 1.0 / rate_hz) / duration_s
    return amplitude * (10 * s**3 - 15 * s**4 + 6 * s**5)


@pytest.mark.parametrize("rate_hz", [120.0, 200.0])
def test_quintic_jerk_matches_its_analytic_integral(rate_hz: float) -> None:
    # θ = A(10s³ − 15s⁴ + 6s⁵): ∫ θ'''² dt = 720 A² / T⁵; the order-5 filter is exact on a quintic
    yaw, pitch = _quintic(0.6, 1.3, rate_hz), _quintic(-0.2, 1.3, rate_hz)
    expected = 720.0 * (0.6**2 + 0.2**2) / 1.3**5
    assert jerk_cost(np.column_stack([yaw, pitch, 0 * yaw]), rate_hz) == pytest.approx(expected, rel=1e-3)


def test_sinusoid_jerk_matches_its_analytic_integral() -> None:
    # θ = a sin(ωt) over whole periods: ∫ (a ω³ cos ωt)² dt = a² ω⁶ T / 2
    rate, a, omega, periods = 200.0, 0.1, 2 * np.pi * 1.0, 2
    t = np.arange(0.0, periods + 1e-9, 1.0 / rate)
    expected = a**2 * omega**6 * periods / 2
    assert jerk_cost(a * np.sin(omega * t), rate) == pytest.approx(expected, rel=2e-3)


def test_ratios_and_errors() -> None:
    assert relative_jerk_error(1.12, 1.0) == pytest.approx(0.12)
    assert relative_jerk_error(1e-6, 1.0) == pytest.approx(1.0, abs=1e-5)  # saturates for too smooth
    assert log_jerk_ratio(2.0, 1.0) == pytest.approx(np.log(2)) == pytest.approx(log_jerk_ratio(0.5, 1.0))
    assert rms_angle_error(np.full((10, 3), 0.02), np.zeros((10, 3))) == pytest.approx(0.02)


def test_dimensionless_smoothness_of_minimum_jerk_and_of_a_rougher_movement() -> None:
    rate = 200.0
    smooth = _quintic(0.5, 1.2, rate)
    # LDLJ of minimum jerk: −ln(720 / 1.875²)
    assert log_dimensionless_jerk(smooth, rate) == pytest.approx(-np.log(720 / 1.875**2), abs=1e-3)
    t = np.arange(len(smooth)) / rate
    rough = smooth + 0.01 * np.sin(2 * np.pi * 6 * t) * np.sin(np.pi * t / 1.2)
    assert log_dimensionless_jerk(rough, rate) < log_dimensionless_jerk(smooth, rate)
    assert spectral_arc_length(rough, rate) < spectral_arc_length(smooth, rate) < 0


def test_the_filter_is_fixed_in_advance_and_bad_input_is_named() -> None:
    assert savgol_window_samples(200.0) == 41 and savgol_window_samples(120.0) == 25
    with pytest.raises(ValueError, match="need at least 41 samples"):
        jerk_cost(np.zeros((20, 3)), 200.0)
    with pytest.raises(ValueError, match="same shape"):
        rms_angle_error(np.zeros((10, 3)), np.zeros((11, 3)))
    with pytest.raises(ValueError, match="human model's jerk must be positive"):
        relative_jerk_error(1.0, 0.0)
    with pytest.raises(ValueError, match="finite array"):
        jerk_cost(np.full((50, 3), np.nan), 200.0)
