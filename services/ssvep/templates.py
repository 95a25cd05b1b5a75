"""Phase-locked class templates from cued calibration epochs: what TRCA and TDCA share.

Both decoders compare a window with each class's template, the average calibration response, at
the stimulus phase the window starts at. Because the stimuli here flicker continuously, every
epoch comes with the phase of each stimulus at its first sample (from the ``ui/stimuli``
convention):

- fitting crops each calibration epoch of class ``k`` to start at the next zero of stimulus
  ``k``'s phase, so the templates start at phase zero;
- a window that starts at phase ``phi_k`` is compared with the template of class ``k`` from
  sample ``phi_k / (2 pi f_k) * fs`` on (interpolated between samples), i.e. at the same phase.

Calibration epochs whose power is far above the rest (a blink or a muscle burst) are dropped
before fitting: one such epoch otherwise dominates the covariance estimates of either method.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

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


class PhaseLockedTemplates:
    """Base of the template-matching decoders over ``frequencies_hz`` (one class each).

    Parameters
    ----------
    window_s : float
        Length of the windows it will classify [s]; templates are kept one period longer.
    n_bands : int
        Filter-bank bands used; sub-band weights ``m**-a + b``.
    max_power_ratio : float
        Drop calibration epochs with power above this multiple of the median epoch power.
    fold_periods : bool
        Average each template also over the later whole stimulus periods of the epochs: a 4 s
        epoch holds 8-17 copies of a 2 s template at 6-10 Hz, so the template is far less noisy
        than a mean of 6 epochs.

    Subclasses implement :meth:`fit` and :meth:`tail_decision_function`.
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
        fold_periods: bool = False,
    ) -> None:
        self.frequencies_hz = frequencies_hz
        self.window_s = window_s
        self.sample_rate_hz = sample_rate_hz
        self.n_bands = n_bands
        self.weight_a = weight_a
        self.weight_b = weight_b
        self.max_power_ratio = max_power_ratio
        self.fold_periods = fold_periods

    @property
    def window_samples(self) -> int:
        return round(self.window_s * self.sample_rate_hz)

    def template_samples(self) -> int:
        """Template length: the window plus one period of the slowest stimulus."""
        return self.window_samples + int(np.ceil(self.sample_rate_hz / min(self.frequencies_hz))) + 1

    def _fit_templates(
        self, X: np.ndarray, y: np.ndarray, start_phase_rad: np.ndarray | None, whole_epochs: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        """Align the epochs, drop the outliers and set ``templates_``, ``weights_``, ``classes_``.

        Parameters as :meth:`TRCA.fit <services.ssvep.trca.TRCA.fit>`. Returns the kept epochs,
        aligned to their own class's phase zero (n_kept, n_bands, n_channels, n_aligned) with
        ``n_aligned`` the usable epoch length (``whole_epochs``) or the template length, and their
        labels. ``templates_``: (n_bands, n_classes, n_channels, template_samples())."""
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
        full_length = usable if whole_epochs else length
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
        self.weights_ = subband_weights(self.n_bands, self.weight_a, self.weight_b)
        self.classes_ = np.arange(n_classes)
        return aligned, y

    def _class_template(self, epochs: np.ndarray, frequency_hz: float, length: int) -> np.ndarray:
        """Mean of one class's phase-aligned epochs (n, n_bands, n_channels, n_samples), first ``length``
        samples; with ``fold_periods``, also averaged over every whole stimulus period the epochs hold
        beyond ``length`` (the response is periodic in the stimulus, so the copies agree)."""
        if not self.fold_periods:
            return epochs[..., :length].mean(axis=0)
        period = self.sample_rate_hz / frequency_hz
        shifts = [j * period for j in range(int((epochs.shape[-1] - length - 1) // period) + 1)]
        return np.mean([fractional_slice(epochs, d, length).mean(axis=0) for d in shifts], axis=0)

    def _template_offsets(self, X: np.ndarray, start_phase_rad: np.ndarray | None) -> np.ndarray:
        """Checked windows' template start per class, (n_trials, n_classes) [samples, fractional]."""
        n_trials, n = X.shape[0], X.shape[-1]
        n_classes = len(self.frequencies_hz)
        if n > self.window_samples:
            raise DecoderInputError(f"windows of {n} samples are longer than the fitted window ({self.window_samples})")
        phases = (
            np.zeros((n_trials, n_classes)) if start_phase_rad is None else np.asarray(start_phase_rad, dtype=float)
        )
        if phases.shape != (n_trials, n_classes):
            raise DecoderInputError(f"start_phase_rad must have shape {(n_trials, n_classes)}, got {phases.shape}")
        return np.stack(
            [phase_offset_samples(phases[:, k], f, self.sample_rate_hz) for k, f in enumerate(self.frequencies_hz)],
            axis=1,
        )

    def fit(self, X: np.ndarray, y: np.ndarray, start_phase_rad: np.ndarray | None = None) -> PhaseLockedTemplates:
        """Learn templates and filters from labelled calibration epochs (see the subclasses)."""
        raise NotImplementedError

    def tail_decision_function(
        self, X: np.ndarray, start_phase_rad: np.ndarray | None, tails: Sequence[int]
    ) -> np.ndarray:
        """Scores of the newest ``t`` samples of each window for each ``t`` in ``tails``, shape
        (n_trials, n_tails, n_classes)."""
        raise NotImplementedError

    def decision_function(self, X: np.ndarray, start_phase_rad: np.ndarray | None = None) -> np.ndarray:
        """Weighted sub-band scores of each class's template, shape (n_trials, n_classes).

        ``start_phase_rad`` (n_trials, n_classes): each stimulus's phase at each window's first sample.
        """
        X = as_banded(X, self.n_bands)
        return self.tail_decision_function(X, start_phase_rad, (X.shape[-1],))[:, 0]

    def predict(self, X: np.ndarray, start_phase_rad: np.ndarray | None = None) -> np.ndarray:
        return np.argmax(self.decision_function(X, start_phase_rad), axis=1)
