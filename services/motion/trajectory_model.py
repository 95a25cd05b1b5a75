"""A trajectory over time as the paper models it: one GMM/GMR of ``(t, y_j)`` per output coordinate.

Seed 000 uses "four Gaussian distributions for each Cartesian coordinate for the arm, and four
for each rotational axis of the head and torso": each coordinate ``y_j`` gets its own 2-D GMM over
(time, coordinate) and its own regression on time. Coordinates are therefore conditionally
independent given time (the covariance returned is diagonal); ``joint=True`` fits one GMM over
time and all coordinates instead, which keeps their correlations.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from services.motion.gmr import GaussianMixtureRegression, NotFittedError, as_matrix


class TimeTrajectoryModel:
    """Regression of a trajectory ``y(t)`` (d coordinates) on time from several demonstrations.

    Parameters
    ----------
    n_components : Gaussians per coordinate (per model when ``joint``); the paper's 4.
    joint : one GMM over ``(t, y_1..y_d)`` instead of one per coordinate.
    reg_covar, random_state : passed to :class:`GaussianMixtureRegression`.

    Learned: ``regressions_`` (list of fitted GMRs: one per coordinate, or one), ``n_outputs_``,
    ``time_range_s_`` (2,) [s]: the demonstrated time span.
    """

    def __init__(self, n_components: int = 4, joint: bool = False, reg_covar: float = 1e-6, random_state: int = 0):
        self.n_components = n_components
        self.joint = joint
        self.reg_covar = reg_covar
        self.random_state = random_state

    def fit(self, times_s: Sequence[np.ndarray], values: Sequence[np.ndarray]) -> TimeTrajectoryModel:
        """Fit on demonstrations: ``times_s[i]`` (n_i,) [s] and ``values[i]`` (n_i, d) (the data's unit)."""
        if len(times_s) == 0 or len(times_s) != len(values):
            raise ValueError(
                f"need one or more demonstrations, as many time arrays as value arrays "
                f"(got {len(times_s)} and {len(values)})"
            )
        t = np.concatenate([as_matrix(ti, f"times_s[{i}]", 1)[:, 0] for i, ti in enumerate(times_s)])
        y_parts = [as_matrix(v, f"values[{i}]") for i, v in enumerate(values)]
        if len({p.shape[1] for p in y_parts}) != 1:
            raise ValueError(f"demonstrations have different numbers of coordinates: {[p.shape[1] for p in y_parts]}")
        y = np.vstack(y_parts)
        if len(y) != len(t):
            raise ValueError("each demonstration needs as many time stamps as value rows")
        columns = [y] if self.joint else [y[:, [j]] for j in range(y.shape[1])]
        self.regressions_ = [
            GaussianMixtureRegression(self.n_components, self.reg_covar, self.random_state).fit(t, c) for c in columns
        ]
        self.n_outputs_ = y.shape[1]
        self.time_range_s_ = np.array([t.min(), t.max()])
        return self

    def predict_with_covariance(self, times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Mean (n, d) and covariance (n, d, d) at ``times_s`` (n,) [s]."""
        if not hasattr(self, "regressions_"):
            raise NotFittedError("TimeTrajectoryModel is not fitted: call fit(times_s, values) first")
        t = as_matrix(times_s, "times_s", 1)
        if self.joint:
            return self.regressions_[0].predict_with_covariance(t)
        parts = [gmr.predict_with_covariance(t) for gmr in self.regressions_]
        mean = np.hstack([m for m, _ in parts])
        covariance = np.zeros((len(t), self.n_outputs_, self.n_outputs_))
        for j, (_, c) in enumerate(parts):
            covariance[:, j, j] = c[:, 0, 0]
        return mean, covariance

    def predict(self, times_s: np.ndarray) -> np.ndarray:
        """Mean trajectory (n, d) at ``times_s`` (n,) [s]."""
        return self.predict_with_covariance(times_s)[0]
