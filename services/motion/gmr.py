"""Gaussian mixture regression (Calinon et al. 2007; Sung 2004): a GMM of the joint density of
inputs and outputs, conditioned on the inputs.

The joint GMM ``p(x, y) = Σ_k π_k N([x; y]; μ_k, Σ_k)`` is fitted with scikit-learn's
``GaussianMixture`` (EM, full covariances). Regression is written here: for an input ``x`` the
responsibilities ``h_k(x) ∝ π_k N(x; μ_k^x, Σ_k^xx)``, the per-component conditionals

    μ_k(x) = μ_k^y + Σ_k^yx (Σ_k^xx)⁻¹ (x − μ_k^x),   Σ_k^y|x = Σ_k^yy − Σ_k^yx (Σ_k^xx)⁻¹ Σ_k^xy,

and the mixture's mean ``μ(x) = Σ h_k μ_k(x)`` and covariance
``Σ(x) = Σ h_k (Σ_k^y|x + μ_k(x) μ_k(x)ᵀ) − μ(x) μ(x)ᵀ`` (the law of total covariance).

With one component and ``reg_covar=0`` this is ordinary least squares with an intercept (the
component's mean and covariance are the sample mean and the biased sample covariance).
"""

from __future__ import annotations

import numpy as np
from scipy.special import logsumexp
from sklearn.mixture import GaussianMixture
from threadpoolctl import threadpool_limits


class NotFittedError(RuntimeError):
    """A model used before ``fit`` (or before its parameters were loaded)."""


def as_matrix(values: np.ndarray, name: str, n_columns: int | None = None) -> np.ndarray:
    """``values`` as a finite float array (n, d) (a 1-D array is one column); a clear error otherwise."""
    arr = np.asarray(values, dtype=float)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2 or arr.shape[0] == 0:
        raise ValueError(f"{name} must be a non-empty array of shape (n_samples, n_features), got {np.shape(values)}")
    if n_columns is not None and arr.shape[1] != n_columns:
        raise ValueError(f"{name} must have {n_columns} columns (as at fit), got {arr.shape[1]}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} holds NaN or infinite values")
    return arr


class GaussianMixtureRegression:
    """GMM over ``[x, y]`` and its regression of ``y`` on ``x``.

    Parameters
    ----------
    n_components : number of Gaussians (the paper uses 4 per coordinate).
    reg_covar : added to the diagonal of each covariance at fit (scikit-learn's meaning); 0 for none.
    random_state : seed of the EM initialisation (k-means++ seeding), so fits are deterministic.
    n_init, max_iter, tol : EM restarts, iterations and convergence threshold (scikit-learn's).

    Learned attributes: ``weights_`` (k,), ``means_`` (k, d_in + d_out), ``covariances_``
    (k, d_in + d_out, d_in + d_out), ``n_inputs_`` (d_in), ``n_outputs_`` (d_out); units those of
    the data (inputs first).
    """

    def __init__(
        self,
        n_components: int = 4,
        reg_covar: float = 1e-6,
        random_state: int = 0,
        n_init: int = 1,
        max_iter: int = 100,
        tol: float = 1e-3,
    ) -> None:
        self.n_components = n_components
        self.reg_covar = reg_covar
        self.random_state = random_state
        self.n_init = n_init
        self.max_iter = max_iter
        self.tol = tol

    def fit(self, x: np.ndarray, y: np.ndarray) -> GaussianMixtureRegression:
        """Fit the joint GMM to inputs ``x`` (n, d_in) and outputs ``y`` (n, d_out) (1-D: one column)."""
        x, y = as_matrix(x, "x"), as_matrix(y, "y")
        if len(x) != len(y):
            raise ValueError(f"x has {len(x)} samples but y has {len(y)}")
        if self.n_components < 1 or len(x) < self.n_components:
            raise ValueError(f"n_components must be in [1, n_samples={len(x)}], got {self.n_components}")
        # EM on 2-4 dimensions never gains from BLAS threads; on a shared machine they cost 60x (81 s -> 1.3 s)
        with threadpool_limits(limits=1):
            mixture = self._mixture().fit(np.hstack([x, y]))
        self.set_params_arrays(mixture.weights_, mixture.means_, mixture.covariances_, x.shape[1])
        return self

    def _mixture(self) -> GaussianMixture:
        return GaussianMixture(
            n_components=self.n_components,
            covariance_type="full",
            # k-means++ seeding: 4x faster than k-means' Lloyd iterations; one component needs no seeding
            # (and k-means++ would start it from a single sample, singular without reg_covar)
            init_params="kmeans" if self.n_components == 1 else "k-means++",
            reg_covar=self.reg_covar,
            random_state=self.random_state,
            n_init=self.n_init,
            max_iter=self.max_iter,
            tol=self.tol,
        )

    def set_params_arrays(self, weights: np.ndarray, means: np.ndarray, covariances: np.ndarray, n_inputs: int) -> None:
        """Set the learned state directly (used by the model file); checks the shapes."""
        weights, means, covariances = (np.asarray(a, dtype=float) for a in (weights, means, covariances))
        k, d = means.shape
        if weights.shape != (k,) or covariances.shape != (k, d, d) or not 0 < n_inputs < d:
            raise ValueError(
                f"inconsistent GMM parameters: weights {weights.shape}, means {means.shape}, "
                f"covariances {covariances.shape}, {n_inputs} inputs"
            )
        self.weights_, self.means_, self.covariances_ = weights, means, covariances
        self.n_inputs_, self.n_outputs_ = int(n_inputs), int(d - n_inputs)
        i = self.n_inputs_
        self._xx_ = covariances[:, :i, :i]
        self._yx_ = covariances[:, i:, :i]
        # (Σ_xx)⁻¹ Σ_xy per component, solved once: (k, d_in, d_out)
        self._gain_ = np.linalg.solve(self._xx_, covariances[:, :i, i:])
        self._yy_given_x_ = covariances[:, i:, i:] - self._yx_ @ self._gain_
        sign, logdet = np.linalg.slogdet(self._xx_)
        if np.any(sign <= 0):
            raise ValueError("a component's input covariance is not positive definite")
        self._log_norm_ = np.log(weights) - 0.5 * (logdet + i * np.log(2.0 * np.pi))

    def _check_fitted(self) -> None:
        if not hasattr(self, "weights_"):
            raise NotFittedError(f"{type(self).__name__} is not fitted: call fit(x, y) first")

    def responsibilities(self, x: np.ndarray) -> np.ndarray:
        """``h_k(x)`` (n, k): each component's share of the input density at each row of ``x`` (n, d_in)."""
        self._check_fitted()
        x = as_matrix(x, "x", self.n_inputs_)
        diff = x[:, None, :] - self.means_[None, :, : self.n_inputs_]  # (n, k, d_in)
        solved = np.linalg.solve(self._xx_[None], diff[..., None])[..., 0]
        log_p = self._log_norm_[None, :] - 0.5 * np.einsum("nki,nki->nk", diff, solved)
        return np.exp(log_p - logsumexp(log_p, axis=1, keepdims=True))

    def predict(self, x: np.ndarray) -> np.ndarray:
        """Conditional mean ``E[y | x]`` (n, d_out) at inputs ``x`` (n, d_in)."""
        return self.predict_with_covariance(x)[0]

    def predict_with_covariance(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Conditional mean (n, d_out) and covariance (n, d_out, d_out) of ``y`` at inputs ``x`` (n, d_in)."""
        self._check_fitted()
        x = as_matrix(x, "x", self.n_inputs_)
        h = self.responsibilities(x)  # (n, k)
        diff = x[:, None, :] - self.means_[None, :, : self.n_inputs_]  # (n, k, d_in)
        mu_k = self.means_[None, :, self.n_inputs_ :] + np.einsum("kio,nki->nko", self._gain_, diff)
        mean = np.einsum("nk,nko->no", h, mu_k)
        second = self._yy_given_x_[None] + mu_k[..., :, None] * mu_k[..., None, :]  # (n, k, o, o)
        covariance = np.einsum("nk,nkop->nop", h, second) - mean[:, :, None] * mean[:, None, :]
        return mean, 0.5 * (covariance + np.swapaxes(covariance, 1, 2))
