"""Task-discriminant component analysis (Liu et al. 2021), with a filter bank and phase-locked templates.

TDCA is a template matcher like ensemble TRCA (:mod:`services.ssvep.trca`), with two changes that
matter for short windows and few calibration trials:

- **Delay embedding.** Each window ``X`` (channels x samples) is stacked with copies of itself
  shifted by ``1 .. l-1`` samples, ``X~`` (``l * channels`` rows), so one filter is a spatio-temporal
  filter: it can line up channels whose responses differ in phase, which a purely spatial filter
  cannot (the synthetic EEG here, like real EEG, has a phase per channel and harmonic).
- **Projection augmentation and a discriminant.** ``X~`` is augmented with its orthogonal
  projection onto the stimulus's sine/cosine subspace, ``[X~, X~ P_k]`` with ``P_k = Q_k Q_k'``;
  one set of ``n_components`` filters ``W`` per band maximises between-class over within-class
  scatter of the augmented calibration data (a generalised eigenproblem, as multi-class LDA).

A window's score for class ``k`` (per band, combined as ``sum_m w_m rho_m``) is the cosine
similarity of ``[W' X~, W' X~ P_k]`` and ``[W' T~_k, W' T~_k P_k]``, with ``T_k`` the class's
phase-aligned template at the window's stimulus phase (the filter bank makes the signals zero
mean, so this is the correlation of Liu et al. up to the signals' small means). Calibration
epochs are cut into window-length training segments, one per stimulus period, so 6 epochs of 4 s
give 70-120 segments per class for the scatter estimates.

:meth:`TDCA.tail_decision_function` scores nested tails of a window (as TRCA's) at a cost of
about 0.5 ms for five tails of a 2 s window: everything that depends only on the template and
the window's phase (the template side's projections and norms) is precomputed for every whole
sample of phase and interpolated, exactly, between them.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np
from scipy import linalg

from services.ssvep.arrays import DecoderInputError, as_banded
from services.ssvep.references import sine_cosine_references
from services.ssvep.templates import PhaseLockedTemplates, fractional_slice


def delay_embed(x: np.ndarray, n_delays: int) -> np.ndarray:
    """``(..., C, n) -> (..., C * l, n - l + 1)``: rows ``x(t), x(t+1), ..., x(t+l-1)`` (``l = n_delays``)."""
    n = x.shape[-1] - n_delays + 1
    return np.concatenate([x[..., j : j + n] for j in range(n_delays)], axis=-2)


def orthonormal_references(frequency_hz: float, n_harmonics: int, n_samples: int, sample_rate_hz: float) -> np.ndarray:
    """Orthonormal basis (n_samples, 2 * n_harmonics) of the sine/cosine subspace of ``frequency_hz``
    and its harmonics; the subspace (so ``Q Q'``) does not depend on where the samples start."""
    q, _ = np.linalg.qr(
        sine_cosine_references(frequency_hz, tuple(range(1, n_harmonics + 1)), n_samples, sample_rate_hz)
    )
    return q


class TDCA(PhaseLockedTemplates):
    """TDCA classifier over ``frequencies_hz``; parameters as :class:`PhaseLockedTemplates` plus:

    n_delays : int
        ``l``, the delay-embedding depth (5 samples, 20 ms at 256 Hz, as Liu et al.).
    n_components : int
        Discriminant filters kept per band.
    n_harmonics : int
        Harmonics in the projection subspace.
    regularization : float
        Shrinkage of the within-class scatter towards its mean eigenvalue.
    """

    def __init__(
        self,
        frequencies_hz: Sequence[float],
        window_s: float,
        sample_rate_hz: float = 256.0,
        n_bands: int = 5,
        weight_a: float = 1.25,
        weight_b: float = 0.25,
        max_power_ratio: float = 3.0,
        fold_periods: bool = True,
        n_delays: int = 5,
        n_components: int = 8,
        n_harmonics: int = 5,
        regularization: float = 1e-3,
    ) -> None:
        super().__init__(
            frequencies_hz, window_s, sample_rate_hz, n_bands, weight_a, weight_b, max_power_ratio, fold_periods
        )
        if n_delays < 1 or n_components < 1 or n_harmonics < 1:
            raise ValueError(
                f"n_delays, n_components and n_harmonics must be >= 1, got {n_delays}, {n_components}, {n_harmonics}"
            )
        self.n_delays = n_delays
        self.n_components = n_components
        self.n_harmonics = n_harmonics
        self.regularization = regularization

    def fit(self, X: np.ndarray, y: np.ndarray, start_phase_rad: np.ndarray | None = None) -> TDCA:
        """Learn templates and discriminant filters from labelled calibration epochs (arguments as
        :meth:`services.ssvep.trca.TRCA.fit`); the epochs must hold at least one window plus one period."""
        aligned, y = self._fit_templates(X, y, start_phase_rad, whole_epochs=True)
        n_classes = len(self.frequencies_hz)
        n = self.window_samples
        n_embedded = n - self.n_delays + 1
        rows = aligned.shape[2] * self.n_delays
        if self.n_components > rows:
            raise DecoderInputError(f"n_components {self.n_components} exceeds the {rows} delay-embedded rows")
        q = [orthonormal_references(f, self.n_harmonics, n_embedded, self.sample_rate_hz) for f in self.frequencies_hz]
        filters = np.empty((self.n_bands, rows, self.n_components))
        for m in range(self.n_bands):
            within = np.zeros((rows, rows))
            n_segments = 0
            means, projected_means = [], []
            for k in range(n_classes):
                segments = delay_embed(self._segments(aligned[y == k, m], self.frequencies_hz[k], n), self.n_delays)
                segments = segments - segments.mean(axis=-1, keepdims=True)
                mean = segments.mean(axis=0)
                deviation = segments - mean
                deviation_q = deviation @ q[k]
                within += np.einsum("ics,ids->cd", deviation, deviation) + np.einsum(
                    "ics,ids->cd", deviation_q, deviation_q
                )
                n_segments += len(segments)
                means.append(mean)
                projected_means.append(mean @ q[k] @ q[k].T)
            grand, grand_projected = np.mean(means, axis=0), np.mean(projected_means, axis=0)
            between = np.zeros((rows, rows))
            for mean, projected in zip(means, projected_means, strict=True):
                d, dp = mean - grand, projected - grand_projected
                between += d @ d.T + dp @ dp.T
            within /= n_segments
            within += self.regularization * np.trace(within) / rows * np.eye(rows)
            _, vectors = linalg.eigh(between / n_classes, within, subset_by_index=[rows - self.n_components, rows - 1])
            filters[m] = vectors[:, ::-1]
        self.filters_ = filters  # (n_bands, n_channels * n_delays, n_components)
        return self

    def _segments(self, epochs: np.ndarray, frequency_hz: float, n: int) -> np.ndarray:
        """Window-length pieces of phase-aligned epochs (n_epochs, n_channels, n_aligned), one starting
        at each whole stimulus period (so all at phase zero): (n_segments, n_channels, n)."""
        period = self.sample_rate_hz / frequency_hz
        starts = [j * period for j in range(int((epochs.shape[-1] - n - 1) // period) + 1)]
        return np.concatenate([fractional_slice(epochs, s, n) for s in starts])

    # -- scoring ---------------------------------------------------------------------------
    def tail_decision_function(
        self, X: np.ndarray, start_phase_rad: np.ndarray | None, tails: Sequence[int]
    ) -> np.ndarray:
        """Scores of the newest ``t`` samples of each window for each ``t`` in ``tails``, shape
        (n_trials, n_tails, n_classes) (module docstring). Each tail is compared with the matching
        stretch of the phase-aligned template and projected on the sine/cosine subspace of its
        own length."""
        X = as_banded(X, self.n_bands)
        n_trials, _, _, n = X.shape
        if not tails or any(not self.n_delays + 1 <= t <= n for t in tails):
            raise DecoderInputError(
                f"tails must be between {self.n_delays + 1} and the window's {n} samples, got {list(tails)}"
            )
        offsets = self._template_offsets(X, start_phase_rad)
        tail_key = tuple(int(t) for t in tails)
        side = self._template_side(n, tail_key)
        n_embedded = n - self.n_delays + 1
        kept = np.asarray(tail_key) - self.n_delays + 1  # embedded samples per tail
        last = kept - 1
        bands = self.n_bands

        def tail_sums(v: np.ndarray) -> np.ndarray:  # (..., n_embedded) -> (..., n_tails)
            return np.cumsum(v[..., ::-1], axis=-1)[..., last]

        scores = np.empty((n_trials, len(tail_key), len(self.frequencies_hz)))
        for i in range(n_trials):
            z = side.filters_t @ delay_embed(X[i, :bands], self.n_delays)  # (bands, d, n_embedded)
            zz = tail_sums(np.einsum("mds,mds->ms", z, z))  # (bands, n_tails)
            # projections of the tails on each class's subspace, from per-segment products with raw references
            zy = np.stack([z[..., a:b] @ side.references[a:b] for a, b in side.segments])  # (segments, bands, d, K*2H)
            zy = np.cumsum(zy[::-1], axis=0)[::-1]  # tail j = segments j..end
            zq = np.einsum("tmdkj,ktjh->mkdth", zy.reshape(*zy.shape[:3], side.n_classes, -1), side.whitening)
            for k in range(side.n_classes):
                s0 = int(np.floor(offsets[i, k]))
                f = offsets[i, k] - s0
                b = (1.0 - f) * side.projected[:, k, :, s0 : s0 + n_embedded] + f * side.projected[
                    :, k, :, s0 + 1 : s0 + 1 + n_embedded
                ]
                zb = tail_sums(np.einsum("mds,mds->ms", z, b))
                bq = (1.0 - f) * side.template_q[k, s0] + f * side.template_q[k, s0 + 1]  # (bands, d, T, 2H)
                bb = (
                    (1.0 - f) ** 2 * side.norm00[k, s0]
                    + 2 * f * (1.0 - f) * side.norm01[k, s0]
                    + f**2 * side.norm00[k, s0 + 1]
                )
                num = zb + np.einsum("mdtj,mdtj->mt", zq[:, k], bq)
                den = (zz + np.einsum("mdtj,mdtj->mt", zq[:, k], zq[:, k])) * (bb + np.einsum("mdtj,mdtj->mt", bq, bq))
                scores[i, :, k] = self.weights_ @ (num / (np.sqrt(den) + 1e-12))
        return scores

    def _template_side(self, n: int, tails: tuple[int, ...]) -> _TemplateSide:
        """Per-window-length and tails precomputation, cached until the model is refitted."""
        cached = getattr(self, "_side_cache", None)  # (filters, templates, {(n, tails): side})
        if cached is None or cached[0] is not self.filters_ or cached[1] is not self.templates_:
            fresh: dict[tuple[int, tuple[int, ...]], _TemplateSide] = {}
            cached = self._side_cache = (self.filters_, self.templates_, fresh)
        sides: dict[tuple[int, tuple[int, ...]], _TemplateSide] = cached[2]
        if (n, tails) not in sides:
            sides[(n, tails)] = _TemplateSide(self, n, tails)
        return sides[(n, tails)]


class _TemplateSide:
    """What TDCA scoring needs that depends only on the model, window length, tails and phase."""

    def __init__(self, model: TDCA, n: int, tails: tuple[int, ...]) -> None:
        fs, l_delays, harmonics = model.sample_rate_hz, model.n_delays, model.n_harmonics
        n_embedded = n - l_delays + 1
        kept = [t - l_delays + 1 for t in tails]
        self.n_classes = len(model.frequencies_hz)
        self.filters_t = np.ascontiguousarray(model.filters_.transpose(0, 2, 1))  # (bands, d, rows)
        # the templates through the filters: (bands, K, d, n_template_embedded)
        self.projected = np.einsum("mrd,mkrs->mkds", model.filters_, delay_embed(model.templates_, l_delays))
        # raw references on the window's embedded time axis, (n_embedded, K * 2H); per tail, the
        # matrix that makes the tail's raw references orthonormal (R^-1 of their QR): (K, T, 2H, 2H)
        raw = [sine_cosine_references(f, tuple(range(1, harmonics + 1)), n_embedded, fs) for f in model.frequencies_hz]
        self.references = np.concatenate(raw, axis=1)
        self.whitening = np.stack(
            [np.stack([linalg.inv(np.linalg.qr(r[n_embedded - t :])[1]) for t in kept]) for r in raw]
        )
        order = np.argsort(kept)[::-1]
        if list(order) != list(range(len(kept))):
            raise DecoderInputError(f"tails must be given longest first, got {list(tails)}")
        starts = [n_embedded - t for t in kept] + [n_embedded]
        self.segments = list(itertools.pairwise(starts))
        # template side for every whole-sample phase offset: projections on each tail's subspace
        # (linear in the template) and squared norms (quadratic: the cross term of neighbours kept)
        bands, _, d, length = self.projected.shape
        n_offsets = length - n_embedded  # offsets 0 .. n_offsets - 1 (a period of the slowest stimulus + 1)
        # the same bases as the window side: a product of two projections is basis-free only if both use one basis
        q_tails = [
            [raw[k][n_embedded - t :] @ self.whitening[k, j] for j, t in enumerate(kept)] for k in range(self.n_classes)
        ]
        last = np.asarray(kept) - 1
        self.template_q = np.empty((self.n_classes, n_offsets, bands, d, len(kept), 2 * harmonics))
        self.norm00 = np.empty((self.n_classes, n_offsets, bands, len(kept)))
        self.norm01 = np.empty((self.n_classes, n_offsets, bands, len(kept)))
        for k in range(self.n_classes):
            for s0 in range(n_offsets):
                b0 = self.projected[:, k, :, s0 : s0 + n_embedded]
                for j, t in enumerate(kept):
                    self.template_q[k, s0, :, :, j] = b0[..., n_embedded - t :] @ q_tails[k][j]
                self.norm00[k, s0] = np.cumsum(np.einsum("mds,mds->ms", b0, b0)[:, ::-1], axis=-1)[:, last]
                if s0 + 1 < n_offsets:
                    b1 = self.projected[:, k, :, s0 + 1 : s0 + 1 + n_embedded]
                    self.norm01[k, s0] = np.cumsum(np.einsum("mds,mds->ms", b0, b1)[:, ::-1], axis=-1)[:, last]
                else:
                    self.norm01[k, s0] = self.norm00[k, s0]
