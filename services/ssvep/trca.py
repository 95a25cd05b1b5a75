"""Task-related component analysis (Nakanishi et al. 2018), single and ensemble, with a filter bank.

TRCA needs epochs locked to the stimulus phase: its templates are averages of calibration epochs,
and a window that starts at another flicker phase does not match them (on this synthetic EEG
accuracy collapses to about chance). Because the stimuli here flicker continuously, every epoch
comes with the phase of each stimulus at its first sample (from the ``ui/stimuli`` convention):

- :meth:`TRCA.fit` crops each calibration epoch of class ``k`` to start at the next zero of
  stimulus ``k``'s phase, so the templates start at phase zero;
- :meth:`TRCA.decision_function` compares a window starting at phase ``phi_k`` with the template
  of class ``k`` from sample ``phi_k / (2 pi f_k) * fs`` on (interpolated between samples), i.e. at the same phase.

For each band and class the spatial filter ``w`` maximises inter-trial covariance,
``w = argmax w' S w / w' Q w`` with ``S = sum_{i != j} X_i X_j'`` and ``Q = sum_i X_i X_i'``.
Ensemble TRCA stacks the filters of every class. Sub-band correlations are combined as
``sum_m w_m rho_m`` (signed: a negative correlation is evidence against the class).

Calibration epochs whose power is far above the rest (a blink or a muscle burst) are dropped
before fitting: one such epoch otherwise dominates ``Q`` and spoils every ensemble filter.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy import linalg

from services.ssvep.arrays import DecoderInputError, as_banded
from services.ssvep.filterbank import subband_weights


def phase_offset_samples(phase_rad: np.ndarray, frequency_hz: float, sample_rate_hz: float) -> np.ndarray:
    """Samples (fractional) from a phase-zero of a flicker at ``frequency_hz`` to a point at ``phase_rad``."""
    return np.mod(phase_rad, 2 * np.pi) / (2 * np.pi * frequency_hz) * sample_rate_hz


def fractional_slice(x: np.ndarray, start: float, length: int) -> np.ndarray:
    """``x[..., start : start + length]`` at a fractional ``start``, by linear interpolation.

    Rounding to whole samples would misalign phases by up to half a sample, 0.5 rad at 40 Hz."""
    whole = int(np.floor(start))
    frac = start - whole
    if frac < 1e-9:
        return x[..., whole : whole + length]
    return (1.0 - frac) * x[..., whole : whole + length] + frac * x[..., whole + 1 : whole + 1 + length]


def trca_filter(trials: np.ndarray, regularization: float = 1e-6) -> np.ndarray:
    """The leading TRCA spatial filter of ``trials`` (n_trials, n_channels, n_samples), shape (n_channels,)."""
    centred = trials - trials.mean(axis=2, keepdims=True)
    total = centred.sum(axis=0)
    q = np.einsum("ics,ids->cd", centred, centred)
    s = total @ total.T - q
    q = q + regularization * np.trace(q) / q.shape[0] * np.eye(q.shape[0])
    _, vectors = linalg.eigh(s, q, subset_by_index=[q.shape[0] - 1, q.shape[0] - 1])
    return vectors[:, 0]


class TRCA:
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
        self.frequencies_hz = frequencies_hz
        self.window_s = window_s
        self.sample_rate_hz = sample_rate_hz
        self.ensemble = ensemble
        self.n_bands = n_bands
        self.weight_a = weight_a
        self.weight_b = weight_b
        self.max_power_ratio = max_power_ratio
        self.filters_from_whole_epoch = filters_from_whole_epoch
        self.fold_periods = fold_periods

    @property
    def window_samples(self) -> int:
        return round(self.window_s * self.sample_rate_hz)

    def template_samples(self) -> int:
        """Template length: the window plus one period of the slowest stimulus."""
        return self.window_samples + int(np.ceil(self.sample_rate_hz / min(self.frequencies_hz))) + 1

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
        X = as_banded(X, self.n_bands)
        y = np.asarray(y, dtype=int)
        n_classes = len(self.frequencies_hz)
        if y.shape != (X.shape[0],):
            raise DecoderInputError(f"y must have one label per trial ({X.shape[0]}), got shape {y.shape}")
        missing = sorted(set(range(n_classes)) - set(y.tolist()))
        if missing:
            raise DecoderInputError(f"no calibration epochs for classes {missing}")
        phases = np.zeros(X.shape[0]) if start_phase_rad is None else np.asarray(start_phase_rad, dtype=float)
        if phases.ndim == 2:
            phases = phases[np.arange(X.shape[0]), y]
        length = self.template_samples()
        # crop each epoch to the next phase zero of its own class's stimulus
        shifts = np.array(
            [phase_offset_samples(-phases[i], self.frequencies_hz[k], self.sample_rate_hz) for i, k in enumerate(y)]
        )
        usable = X.shape[-1] - int(np.ceil(shifts.max())) - 1
        if usable < length:
            raise DecoderInputError(
                f"calibration epochs need {length + int(np.ceil(shifts.max())) + 1} samples to align to the stimulus phase, got {X.shape[-1]}"
            )
        full_length = usable if self.filters_from_whole_epoch else length
        aligned = np.stack(
            [fractional_slice(epoch[: self.n_bands], d, full_length) for epoch, d in zip(X, shifts, strict=True)]
        )
        power = np.mean(aligned[:, 0] ** 2, axis=(1, 2))
        keep = power <= self.max_power_ratio * np.median(power)
        for k in range(n_classes):  # never drop a class below two epochs
            if np.sum(keep & (y == k)) < 2:
                keep[y == k] = True
        self.rejected_trials_ = np.flatnonzero(~keep)
        aligned, y = aligned[keep], y[keep]
        self.templates_ = np.stack(
            [self._class_template(aligned[y == k], self.frequencies_hz[k], length) for k in range(n_classes)], axis=1
        )
        # templates_: (n_bands, n_classes, n_channels, length)
        filters = np.empty((self.n_bands, n_classes, X.shape[2]))
        for m in range(self.n_bands):
            for k in range(n_classes):
                filters[m, k] = trca_filter(aligned[y == k, m])
        self.filters_ = filters  # (n_bands, n_classes, n_channels)
        self.weights_ = subband_weights(self.n_bands, self.weight_a, self.weight_b)
        self.classes_ = np.arange(n_classes)
        return self

    def _class_template(self, epochs: np.ndarray, frequency_hz: float, length: int) -> np.ndarray:
        """Mean of one class's phase-aligned epochs (n, n_bands, n_channels, n_samples), first ``length``
        samples; with ``fold_periods``, also averaged over every whole stimulus period the epochs hold
        beyond ``length`` (the response is periodic in the stimulus, so the copies agree)."""
        if not self.fold_periods:
            return epochs[..., :length].mean(axis=0)
        period = self.sample_rate_hz / frequency_hz
        shifts = [j * period for j in range(int((epochs.shape[-1] - length - 1) // period) + 1)]
        return np.mean([fractional_slice(epochs, d, length).mean(axis=0) for d in shifts], axis=0)

    def decision_function(self, X: np.ndarray, start_phase_rad: np.ndarray | None = None) -> np.ndarray:
        """Weighted sub-band correlations with each class's template, shape (n_trials, n_classes).

        ``start_phase_rad`` (n_trials, n_classes): each stimulus's phase at each window's first sample.
        """
        X = as_banded(X, self.n_bands)
        return self.tail_decision_function(X, start_phase_rad, (X.shape[-1],))[:, 0]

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
        if n > self.window_samples:
            raise DecoderInputError(f"windows of {n} samples are longer than the fitted window ({self.window_samples})")
        if not tails or any(not 2 <= t <= n for t in tails):
            raise DecoderInputError(f"tails must be between 2 and the window's {n} samples, got {list(tails)}")
        phases = (
            np.zeros((n_trials, n_classes)) if start_phase_rad is None else np.asarray(start_phase_rad, dtype=float)
        )
        if phases.shape != (n_trials, n_classes):
            raise DecoderInputError(f"start_phase_rad must have shape {(n_trials, n_classes)}, got {phases.shape}")
        offsets = np.stack(
            [phase_offset_samples(phases[:, k], f, self.sample_rate_hz) for k, f in enumerate(self.frequencies_hz)],
            axis=1,
        )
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

    def predict(self, X: np.ndarray, start_phase_rad: np.ndarray | None = None) -> np.ndarray:
        return np.argmax(self.decision_function(X, start_phase_rad), axis=1)
