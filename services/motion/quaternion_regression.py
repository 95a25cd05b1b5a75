"""Orientation over time regressed on quaternions, in the tangent space about their mean.

Why the tangent space and not the four components with renormalisation: a GMM of raw
``(x, y, z, w)`` components models a 3-D manifold with a 4-D Gaussian, so its mean is off the
unit sphere (shrunk towards the origin where the data spread) and renormalising it is a biased
projection; it also depends on each sample's arbitrary sign (``q`` and ``−q`` are one rotation),
so one flipped frame drags the mean through zero. Here every quaternion is first put in the
mean's hemisphere, then mapped by the logarithm about the mean ``q̄`` to a rotation vector
``r = log(q̄⁻¹ ⊗ q)`` [rad] (3 free coordinates, locally Euclidean, no constraint); GMR works on
``r(t)`` (four components per axis, as the paper); predictions go back by ``q = q̄ ⊗ exp(r)``,
exactly unit norm. The map is faithful while rotations stay well within π of the mean: head and
torso turn less than 90° in these actions (the fit refuses data more than 150° from the mean).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from services.motion import quaternions as Q
from services.motion.gmr import NotFittedError
from services.motion.trajectory_model import TimeTrajectoryModel

MAX_ANGLE_FROM_MEAN_RAD = np.deg2rad(150.0)


class QuaternionTrajectoryModel:
    """Regression of an orientation ``q(t)`` (``[x, y, z, w]``) on time.

    Parameters as :class:`~services.motion.trajectory_model.TimeTrajectoryModel` (``n_components``
    per tangent axis). Learned: ``mean_quaternion_`` (4,) ``[x, y, z, w]``, ``tangent_model_``
    (the GMR of the rotation vector about the mean [rad] on time [s]).
    """

    def __init__(self, n_components: int = 4, joint: bool = False, reg_covar: float = 1e-6, random_state: int = 0):
        self.n_components = n_components
        self.joint = joint
        self.reg_covar = reg_covar
        self.random_state = random_state

    def fit(self, times_s: Sequence[np.ndarray], quaternions: Sequence[np.ndarray]) -> QuaternionTrajectoryModel:
        """Fit on demonstrations ``times_s[i]`` (n_i,) [s], ``quaternions[i]`` (n_i, 4) ``[x, y, z, w]``
        (the frame's orientation in its parent; any sign)."""
        if len(quaternions) == 0:
            raise ValueError("need one or more demonstrations")
        qs = [Q.as_quaternions(q, f"quaternions[{i}]") for i, q in enumerate(quaternions)]
        self.mean_quaternion_ = Q.mean(np.vstack(qs))
        tangents = [self.to_tangent(q) for q in qs]
        self.tangent_model_ = TimeTrajectoryModel(self.n_components, self.joint, self.reg_covar, self.random_state)
        self.tangent_model_.fit(times_s, tangents)
        return self

    def to_tangent(self, q: np.ndarray) -> np.ndarray:
        """Rotation vectors (n, 3) [rad] of quaternions (n, 4) about the fitted mean."""
        if not hasattr(self, "mean_quaternion_"):
            raise NotFittedError("QuaternionTrajectoryModel is not fitted: call fit(times_s, quaternions) first")
        q = Q.align_hemisphere(Q.as_quaternions(q), self.mean_quaternion_)
        r = Q.log_map(Q.multiply(Q.conjugate(self.mean_quaternion_)[None, :], q))
        worst = float(np.max(np.linalg.norm(r, axis=1)))
        if worst > MAX_ANGLE_FROM_MEAN_RAD:
            raise ValueError(
                f"an orientation lies {np.rad2deg(worst):.0f}° from the mean; the tangent-space model needs "
                f"every sample within {np.rad2deg(MAX_ANGLE_FROM_MEAN_RAD):.0f}° of it"
            )
        return r

    def from_tangent(self, r: np.ndarray) -> np.ndarray:
        """Unit quaternions (n, 4) ``[x, y, z, w]`` of rotation vectors (n, 3) [rad] about the mean."""
        return Q.multiply(self.mean_quaternion_[None, :], Q.exp_map(r))

    def predict_with_covariance(self, times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Mean orientation (n, 4) ``[x, y, z, w]`` (unit norm) and the covariance (n, 3, 3) [rad²] of the
        rotation vector in the tangent space about ``mean_quaternion_``, at ``times_s`` (n,) [s]."""
        if not hasattr(self, "tangent_model_"):
            raise NotFittedError("QuaternionTrajectoryModel is not fitted: call fit(times_s, quaternions) first")
        r, covariance = self.tangent_model_.predict_with_covariance(times_s)
        return self.from_tangent(r), covariance

    def predict(self, times_s: np.ndarray) -> np.ndarray:
        """Mean orientation (n, 4) ``[x, y, z, w]`` at ``times_s`` (n,) [s]."""
        return self.predict_with_covariance(times_s)[0]
