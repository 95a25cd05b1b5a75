"""Table I's jerk measure, defined precisely, and the measures reported beside it.

Table I of seed 000 prints its formula garbled; what this project computes is

    J = Σ_axes ∫_{t_0}^{t_1} (d³θ_a/dt³)² dt        [rad²/s⁵]

over the yaw, pitch and roll ``θ_a`` of one body part (head or torso), from motion onset
``t_0`` to its end ``t_1`` with no padding, the third derivative taken by a Savitzky-Golay
filter fixed in advance (polynomial order 5, window 0.2 s, the polynomial fitted to the edge
windows themselves: ``mode="interp"``), the integral by the trapezoidal rule. The relative
error against the human model is ``|1 − J_robot / J_human|`` (0 is a perfect match).

That error rewards a stiff servo more than a human-like shape and saturates at 1 for motion that
is far too smooth, so beside it: ``|ln(J_robot / J_human)|`` (symmetric in too rough and too
smooth), the RMS angle error against the human model, and two dimensionless smoothness measures
of a single movement, the log dimensionless jerk (LDLJ, Hogan & Sternad, *J. Mot. Behav.* 2009;
Balasubramanian et al., *J. NeuroEng. Rehabil.* 2015) and the spectral arc length (SPARC,
Balasubramanian et al. 2015). Both are more negative for less smooth motion.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import savgol_filter

SAVGOL_ORDER = 5
SAVGOL_WINDOW_S = 0.2


def _as_signal(angles: np.ndarray, name: str) -> np.ndarray:
    arr = np.asarray(angles, dtype=float)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2 or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be a finite array (n_samples, n_axes), got shape {np.shape(angles)}")
    return arr


def savgol_window_samples(sample_rate_hz: float) -> int:
    """The odd number of samples closest to :data:`SAVGOL_WINDOW_S` at ``sample_rate_hz`` [Hz]."""
    if not sample_rate_hz > 0:
        raise ValueError(f"sample rate must be positive, got {sample_rate_hz} Hz")
    n = round(SAVGOL_WINDOW_S * sample_rate_hz) | 1
    return max(SAVGOL_ORDER + 2, n)  # order 5 + 2 = 7: the shortest odd window above the order


def derivative(signal: np.ndarray, sample_rate_hz: float, order: int) -> np.ndarray:
    """The ``order``-th time derivative (n, d) of ``signal`` (n, d) sampled at ``sample_rate_hz``
    [Hz] by the fixed Savitzky-Golay filter (unit: the signal's per second^order)."""
    x = _as_signal(signal, "signal")
    window = savgol_window_samples(sample_rate_hz)
    if len(x) < window:
        raise ValueError(
            f"need at least {window} samples ({SAVGOL_WINDOW_S} s at {sample_rate_hz} Hz) for the "
            f"Savitzky-Golay filter, got {len(x)}"
        )
    return np.asarray(
        savgol_filter(x, window, SAVGOL_ORDER, deriv=order, delta=1.0 / sample_rate_hz, axis=0, mode="interp")
    )


def jerk_cost(angles_rad: np.ndarray, sample_rate_hz: float) -> float:
    """``J = Σ_axes ∫ (d³θ/dt³)² dt`` [rad²/s⁵] of ``angles_rad`` (n, n_axes) [rad] sampled at
    ``sample_rate_hz`` [Hz], from the first sample to the last."""
    jerk = derivative(angles_rad, sample_rate_hz, 3)
    return float(np.sum(np.trapezoid(jerk**2, dx=1.0 / sample_rate_hz, axis=0)))


def _check_positive(value: float, name: str) -> None:
    if not (np.isfinite(value) and value > 0):
        raise ValueError(f"{name} jerk must be positive and finite, got {value}")


def relative_jerk_error(j_robot: float, j_human: float) -> float:
    """Table I's ``|1 − J_robot / J_human|`` (dimensionless)."""
    _check_positive(j_human, "the human model's")
    return abs(1.0 - j_robot / j_human)


def log_jerk_ratio(j_robot: float, j_human: float) -> float:
    """``|ln(J_robot / J_human)|`` (dimensionless; 0 is a match, ln 2 a factor of two either way)."""
    _check_positive(j_human, "the human model's")
    _check_positive(j_robot, "the robot's")
    return abs(float(np.log(j_robot / j_human)))


def rms_angle_error(angles_rad: np.ndarray, reference_rad: np.ndarray) -> float:
    """RMS over samples and axes [rad] of ``angles_rad − reference_rad`` (n, n_axes), same time base."""
    a, b = _as_signal(angles_rad, "angles"), _as_signal(reference_rad, "reference")
    if a.shape != b.shape:
        raise ValueError(f"angles {a.shape} and reference {b.shape} must have the same shape (same time base)")
    return float(np.sqrt(np.mean((a - b) ** 2)))


def log_dimensionless_jerk(signal: np.ndarray, sample_rate_hz: float) -> float:
    """LDLJ of a movement ``signal`` (n, d) [any unit]: ``−ln(T³ / v_peak² · ∫ |d³x/dt³|² dt)``,
    ``v_peak`` the peak of the speed ``|dx/dt|`` (dimensionless; minimum jerk gives −ln(204.8) = −5.32)."""
    duration = (len(_as_signal(signal, "signal")) - 1) / sample_rate_hz
    speed = np.linalg.norm(derivative(signal, sample_rate_hz, 1), axis=1)
    jerk = derivative(signal, sample_rate_hz, 3)
    integral = float(np.trapezoid(np.sum(jerk**2, axis=1), dx=1.0 / sample_rate_hz))
    peak = float(speed.max())
    if peak <= 0:
        raise ValueError("the signal does not move (zero peak speed): LDLJ is undefined")
    return -float(np.log(duration**3 / peak**2 * integral))


def spectral_arc_length(
    signal: np.ndarray,
    sample_rate_hz: float,
    pad_level: int = 4,
    cutoff_hz: float = 10.0,
    amplitude_threshold: float = 0.05,
) -> float:
    """SPARC (Balasubramanian et al. 2015) of the speed profile of ``signal`` (n, d): minus the arc
    length of its normalised magnitude spectrum up to an adaptive cut-off (≤ ``cutoff_hz`` [Hz],
    the last frequency whose magnitude is above ``amplitude_threshold``) (dimensionless)."""
    speed = np.linalg.norm(derivative(signal, sample_rate_hz, 1), axis=1)
    n_fft = int(2 ** (np.ceil(np.log2(len(speed))) + pad_level))
    freqs = np.arange(n_fft) * sample_rate_hz / n_fft
    magnitude = np.abs(np.fft.fft(speed, n_fft))
    if magnitude[0] <= 0:
        raise ValueError("the signal does not move (zero mean speed): SPARC is undefined")
    magnitude = magnitude / magnitude[0]
    keep = freqs <= cutoff_hz
    freqs, magnitude = freqs[keep], magnitude[keep]
    above = np.nonzero(magnitude >= amplitude_threshold)[0]
    last = int(above[-1]) + 1
    freqs, magnitude = freqs[:last], magnitude[:last]
    df = np.diff(freqs) / (freqs[-1] - freqs[0]) if last > 1 else np.zeros(0)
    return -float(np.sum(np.sqrt(df**2 + np.diff(magnitude) ** 2)))
