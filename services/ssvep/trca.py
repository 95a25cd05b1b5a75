"""Task-related component analysis (Nakanishi et al. 2018), single and ensemble, with a filter bank.

Templates are phase-locked to the stimuli (:mod:`services.ssvep.templates`: epochs cropped to
their stimulus's phase zero, windows compared at the phase they start at); on this synthetic EEG a
window compared at another flicker phase collapses to about chance.

For each band and class the spatial filter ``w`` maximises inter-trial covariance,
``w = argmax w' S w / w' Q w`` with ``S = sum_{i != j} X_i X_j'`` and ``Q = sum_i X_i X_i'``.
Ensemble TRCA stacks the filters of every class. Sub-band correlations are combined as
``sum_m w_m rho_m`` (signed: a negative correlation is evidence against the class).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy import linalg

from services.ssvep.arrays import DecoderInputError, as_banded
from services.ssvep.templates import PhaseLockedTemplates, fractional_slice


def trca_filter(trials: np.ndarray, regularization: float = 1e-6) -> np.ndarray:
    """The leading TRCA spatial filter of ``trials`` (n_trials, n_channels, n_samples), shape (n_channels,)."""
    centred = trials - trials.mean(axis=2, keepdims=True)
    total = centred.sum(axis=0)
    q = np.einsum("ics,ids->cd", centred, centred)
    s = total @ total.T - q
    q = q + regularization * np.trace(q) / q.shape[0] * np.eye(q.shape[0])
    _, vectors = linalg.eigh(s, q, subset_by_index=[q.shape[0] - 1, q.shape[0] - 1])
    return vectors[:, 0]


class TRCA(PhaseLockedTemplates):
    """TRCA / ensemble TRCA classifier over ``frequencies_hz``.

    Parameters
    ----------
    frequencies_hz : sequence of float
        Stimulus frequencies, one class each.
    window_s : float
        Length of the windows it will classify [s]; templates are kept one period longer.
    sample_rate_hz : float
    ensemble : bool
        Use every class's filters on every class (ensemble TRCA).
    n_bands : int
        Filter-bank bands used; sub-band weights ``m**-a + b``.
    max_power_ratio : float
        Drop calibration epochs with power above this multiple of the median epoch power.
    filters_from_whole_epoch : bool
        Fit the spatial filters on the whole (aligned) calibration epochs rather than only on the
        window length; templates always cover the window (plus one period).
    fold_periods : bool
        Average each template also over the later whole stimulus periods of the epochs (needs
        ``filters_from_whole_epoch``-length epochs): a 4 s epoch holds 8-17 copies of a 2 s
        template at 6-10 Hz, so the template is far less noisy than a mean of 6 epochs.
    """

    def __init__(
        self,
        frequencies_hz: Sequence[float],
        window_s: float,
        sample_rate_hz: float = 256.0,
        ensemble: bool = True,
        n_bands: int = 5,
        weight_a: float = 1.25,
        weight_b: float = 0.25,
        max_power_ratio: float = 3.0,
        filters_from_whole_epoch: bool = True,
        fold_periods: bool = False,
    ) -> None:
        super().__init__(
            frequencies_hz, window_s, sample_rate_hz, n_bands, weight_a, weight_b, max_power_ratio, fold_periods
        )
        self.ensemble = ensemble
        self.filters_from_whole_epoch = filters_from_whole_epoch

    def fit(self, X: np.ndarray, y: np.ndarray, start_phase_rad: np.ndarray | None = None) -> TRCA:
        """Learn templates and spatial filters from labelled calibration epochs.

        Parameters
        ----------
        X : ndarray, shape (n_trials, n_bands, n_channels, n_samples)
            Filtered epochs starting at the same delay after gaze arrival, at least
            ``template_samples()`` plus one period long.
        y : ndarray of int, shape (n_trials,)
            Class index of each epoch.
        start_phase_rad : ndarray, shape (n_trials,) or (n_trials, n_classes), optional
            Phase of the epoch's own stimulus (or of every stimulus) at its first sample;
            ``None``: epochs already start at phase zero.
        """
        aligned, y = self._fit_templates(X, y, start_phase_rad, self.filters_from_whole_epoch)
        n_classes = len(self.frequencies_hz)
        filters = np.empty((self.n_bands, n_classes, X.shape[2]))
        for m in range(self.n_bands):
            for k in range(n_classes):
                filters[m, k] = trca_filter(aligned[y == k, m])
        self.filters_ = filters  # (n_bands, n_classes, n_channels)
        return self

    def tail_decision_function(
        self, X: np.ndarray, start_phase_rad: np.ndarray | None, tails: Sequence[int]
    ) -> np.ndarray:
        """Scores of the newest ``t`` samples of each window for each ``t`` in ``tails``, shape
        (n_trials, n_tails, n_classes), from one projection of the whole window.

        A tail is compared with the matching stretch of the whole window's phase-aligned template
        (the stretch that starts ``n - t`` samples in), so it stays phase-locked; it is centred on
        its own. With ``tails == (n,)`` this is :meth:`decision_function`. Tail sums come from
        cumulative sums, so extra tails cost little.
        """
        X = as_banded(X, self.n_bands)
        n_trials, _, _, n = X.shape
        n_classes = len(self.frequencies_hz)
        if not tails or any(not 2 <= t <= n for t in tails):
            raise DecoderInputError(f"tails must be between 2 and the window's {n} samples, got {list(tails)}")
        offsets = self._template_offsets(X, start_phase_rad)
        t = np.asarray(tails, dtype=float)
        last = np.asarray(tails, dtype=int) - 1

        whole = list(tails) == [n]

        def tail_sums(v: np.ndarray) -> np.ndarray:  # (..., n) -> (..., n_tails): sums over the newest t samples
            return v.sum(axis=-1, keepdims=True) if whole else np.cumsum(v[..., ::-1], axis=-1)[..., last]

        scores = np.zeros((n_trials, len(tails), n_classes))
        projected = self._projected_templates()
        for i in range(n_trials):
            for m in range(self.n_bands):
                # slicing is linear, so slice the projected templates (rows, not channels)
                b = np.stack([fractional_slice(projected[m, k], offsets[i, k], n) for k in range(n_classes)])
                if self.ensemble:  # every class's filter on every class: rows = filters
                    a = (self.filters_[m] @ X[i, m])[None]  # (1, n_filters, n)
                else:  # class k's own filter only: one row per class
                    a = np.einsum("kc,cs->ks", self.filters_[m], X[i, m])[:, None]
                sa, sb = tail_sums(a), tail_sums(b)
                cov = np.sum(tail_sums(a * b) - sa * sb / t, axis=1)  # (n_classes, n_tails)
                var_a = np.sum(tail_sums(a * a) - sa * sa / t, axis=1)
                var_b = np.sum(tail_sums(b * b) - sb * sb / t, axis=1)
                scores[i] += self.weights_[m] * (cov / (np.sqrt(var_a * var_b) + 1e-12)).T
        return scores

    def _projected_templates(self) -> np.ndarray:
        """Templates through the spatial filters, (n_bands, n_classes, n_rows, n_template): every
        class's filter (ensemble) or the class's own (one row); cached until ``templates_`` or
        ``filters_`` is replaced (a refit). Arrays changed in place are not noticed."""
        cached = getattr(self, "_projection_cache", None)  # (templates, filters, ensemble, projected)
        if (
            cached is not None
            and cached[0] is self.templates_
            and cached[1] is self.filters_
            and cached[2] == self.ensemble
        ):
            return cached[3]  # type: ignore[no-any-return]
        if self.ensemble:
            projected = np.einsum("mfc,mkcs->mkfs", self.filters_, self.templates_)
        else:
            projected = np.einsum("mkc,mkcs->mks", self.filters_, self.templates_)[:, :, None]
        # holding the arrays themselves (not their ids) so a refit's new arrays are never mistaken for them
        self._projection_cache = (self.templates_, self.filters_, self.ensemble, projected)
        return projected
