"""Minimum jerk (path and gaze), main-sequence saccades and the human speed profile."""

from __future__ import annotations

import numpy as np
import pytest

from services.motion.demonstrations.profiles import beta_progress
from services.motion.minimum_jerk import minimum_jerk_gaze, minimum_jerk_path, minimum_jerk_progress
from services.motion.saccade import SaccadeProfile, main_sequence_duration_s, main_sequence_peak_velocity_deg_s


def test_minimum_jerk_path_is_straight_with_rest_at_both_ends() -> None:
    t = np.linspace(0, 1.0, 201)
    path = minimum_jerk_path(np.zeros(3), np.array([0.3, 0.1, -0.2]), t, 1.0)
    np.testing.assert_allclose(path[0], 0) and np.testing.assert_allclose(path[-1], [0.3, 0.1, -0.2])
    np.testing.assert_allclose(np.cross(path, [0.3, 0.1, -0.2]), 0, atol=1e-15)
    s, ds, dds = minimum_jerk_progress(t, 1.0)
    assert ds[0] == ds[-1] == 0 and dds[0] == dds[-1] == 0
    assert np.argmax(ds) == 100  # symmetric bell: the peak at mid-movement
    np.testing.assert_allclose(np.gradient(s, t)[5:-5], ds[5:-5], atol=2e-3)


def test_gaze_arrives_with_the_eyes_time_and_the_neck_with_its_own() -> None:
    t = np.arange(0, 1.0, 0.005)
    neck, eyes = minimum_jerk_gaze(np.zeros(2), np.deg2rad([30.0, -10.0]), t)
    gaze = neck + eyes
    at = {x: round(x / 0.005) for x in (0.25, 0.75)}
    np.testing.assert_allclose(gaze[at[0.25] :], np.deg2rad([30.0, -10.0]) + 0 * gaze[at[0.25] :], atol=1e-12)
    np.testing.assert_allclose(neck[at[0.75] :], np.broadcast_to(np.deg2rad([30.0, -10.0]), neck[at[0.75] :].shape))
    np.testing.assert_allclose(eyes[-1], 0, atol=1e-12)  # eyes re-centred once the neck arrives
    assert np.max(np.abs(eyes[:, 0])) > np.deg2rad(10)  # and led the neck on the way


def test_saccades_follow_the_main_sequence() -> None:
    durations = [main_sequence_duration_s(a) for a in (1, 5, 10, 20)]
    peaks = [main_sequence_peak_velocity_deg_s(a) for a in (1, 5, 10, 20)]
    assert np.all(np.diff(durations) > 0) and np.all(np.diff(peaks) > 0)
    assert main_sequence_duration_s(10) == pytest.approx(0.043)
    for amplitude_deg in (2.0, 10.0, 20.0):
        profile = SaccadeProfile.from_main_sequence(np.deg2rad(-amplitude_deg))
        t = np.linspace(0, profile.duration_s, 4001)
        velocity = profile.velocity(t)
        assert np.rad2deg(np.abs(velocity).max()) == pytest.approx(
            main_sequence_peak_velocity_deg_s(amplitude_deg), rel=1e-3
        )
        assert np.rad2deg(profile.position(t[-1:]))[0] == pytest.approx(-amplitude_deg)
        assert np.trapezoid(velocity, t) == pytest.approx(np.deg2rad(-amplitude_deg), rel=1e-4)
    with pytest.raises(ValueError, match="finite angle"):
        main_sequence_duration_s(-1.0)


def test_human_speed_profile_peaks_where_asked() -> None:
    tau = np.linspace(0, 1, 2001)
    for peak in (0.36, 0.43):
        speed = np.gradient(beta_progress(tau, peak), tau)
        assert tau[np.argmax(speed)] == pytest.approx(peak, abs=1e-3)
    with pytest.raises(ValueError, match=r"in \[0.2, 0.8\]"):
        beta_progress(tau, 0.9)
