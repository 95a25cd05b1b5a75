"""GMR: one component is linear regression; the mean stays within the demonstrations' spread."""

from __future__ import annotations

import numpy as np
import pytest

from services.motion.gmr import GaussianMixtureRegression, NotFittedError
from services.motion.trajectory_model import TimeTrajectoryModel


def test_one_component_without_regularisation_is_least_squares() -> None:
    rng = np.random.default_rng(3)
    x = rng.normal(size=(300, 2))
    y = x @ np.array([[1.0, 2.0, 0.5], [-1.0, 0.3, 2.0]]) + 3.0 + 0.1 * rng.normal(size=(300, 3))
    gmr = GaussianMixtureRegression(n_components=1, reg_covar=0.0).fit(x, y)
    design = np.hstack([np.ones((300, 1)), x])
    coef, *_ = np.linalg.lstsq(design, y, rcond=None)
    x_query = rng.normal(size=(40, 2)) * 2.0
    mean, covariance = gmr.predict_with_covariance(x_query)
    np.testing.assert_allclose(mean, np.hstack([np.ones((40, 1)), x_query]) @ coef, rtol=0, atol=1e-12)
    residual = y - design @ coef
    # the conditional covariance of a single Gaussian is the residual covariance, the same everywhere
    np.testing.assert_allclose(covariance, np.broadcast_to(residual.T @ residual / 300, (40, 3, 3)), atol=1e-12)


def _demonstrations(n: int, seed: int) -> tuple[list[np.ndarray], list[np.ndarray]]:
    rng = np.random.default_rng(seed)
    times, values = [], []
    for _ in range(n):
        t = np.linspace(0.0, 1.0, 101)
        amplitude, lag = 1.0 + 0.1 * rng.standard_normal(), 0.03 * rng.standard_normal()
        s = np.clip(t - lag, 0, 1)
        values.append(np.column_stack([amplitude * (10 * s**3 - 15 * s**4 + 6 * s**5), amplitude * np.sin(np.pi * s)]))
        times.append(t)
    return times, values


def test_regressed_mean_lies_within_the_demonstrations_spread() -> None:
    times, values = _demonstrations(12, seed=1)
    model = TimeTrajectoryModel(n_components=4).fit(times, values)
    t = times[0]
    mean, covariance = model.predict_with_covariance(t)
    stack = np.stack(values)  # (n_demos, n_t, 2)
    low, high = stack.min(axis=0), stack.max(axis=0)
    margin = 0.02  # GMR smooths: allow 2 % of the unit amplitude
    assert np.all(mean >= low - margin) and np.all(mean <= high + margin)
    assert np.all(covariance[:, [0, 1], [0, 1]] > 0)
    assert np.allclose(covariance[:, 0, 1], 0.0)  # one model per coordinate: independent given time


def test_joint_model_keeps_correlations_and_is_positive_semidefinite() -> None:
    times, values = _demonstrations(12, seed=2)
    _, covariance = TimeTrajectoryModel(n_components=4, joint=True).fit(times, values).predict_with_covariance(times[0])
    assert np.min(np.linalg.eigvalsh(covariance)) > -1e-12


def test_fits_are_deterministic_for_a_seed() -> None:
    times, values = _demonstrations(6, seed=4)
    a = TimeTrajectoryModel(random_state=7).fit(times, values).predict(times[0])
    b = TimeTrajectoryModel(random_state=7).fit(times, values).predict(times[0])
    np.testing.assert_array_equal(a, b)


def test_bad_input_is_named() -> None:
    with pytest.raises(NotFittedError, match="not fitted"):
        GaussianMixtureRegression().predict(np.zeros((2, 1)))
    with pytest.raises(ValueError, match="x has 3 samples but y has 2"):
        GaussianMixtureRegression(1).fit(np.zeros((3, 1)), np.zeros((2, 1)))
    with pytest.raises(ValueError, match="NaN"):
        GaussianMixtureRegression(1).fit(np.array([0.0, np.nan, 1.0]), np.zeros(3))
    gmr = GaussianMixtureRegression(1).fit(np.arange(10.0), np.arange(10.0))
    with pytest.raises(ValueError, match="must have 1 columns"):
        gmr.predict(np.zeros((4, 2)))
