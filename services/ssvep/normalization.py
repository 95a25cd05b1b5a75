"""Per-class normalisation of decoder scores against unlabelled rest EEG.

On rest EEG (the user looks at no stimulus) raw scores are not equal across classes: 1/f
background correlates more with low-frequency references (6 Hz) and the alpha rhythm with 9-10 Hz.
Scores are therefore expressed as z-scores against each class's own rest distribution, using the
median and the scaled median absolute deviation so a few windows where the user did look at a
stimulus do not move the statistics.
"""

from __future__ import annotations

import numpy as np

MAD_TO_SD = 1.4826


class RestNormalizer:
    """Robust per-class z-scores. Fit on scores of rest windows, shape (n_windows, n_classes).

    Parameters
    ----------
    min_windows : int
        Fewer rest windows than this is an error (the statistics would be noise).
    min_scale : float
        Floor on each class's scale, relative to the median scale over classes.
    """

    def __init__(self, min_windows: int = 20, min_scale: float = 0.2) -> None:
        self.min_windows = min_windows
        self.min_scale = min_scale

    def fit(self, scores: np.ndarray, y: np.ndarray | None = None) -> RestNormalizer:
        scores = np.asarray(scores, dtype=float)
        if scores.ndim != 2 or scores.shape[0] < self.min_windows:
            raise ValueError(
                f"need rest scores of shape (n_windows >= {self.min_windows}, n_classes), got {scores.shape}"
            )
        if not np.all(np.isfinite(scores)):
            raise ValueError("rest scores hold NaN or infinite values")
        self.center_ = np.median(scores, axis=0)
        scale = MAD_TO_SD * np.median(np.abs(scores - self.center_), axis=0)
        floor = self.min_scale * float(np.median(scale)) + 1e-12
        self.scale_ = np.maximum(scale, floor)
        self.n_windows_ = scores.shape[0]
        return self

    def transform(self, scores: np.ndarray) -> np.ndarray:
        """z-scores, same shape as ``scores`` (n_windows, n_classes) or (n_classes,)."""
        return (np.asarray(scores, dtype=float) - self.center_) / self.scale_

    def subset(self, columns: list[int]) -> RestNormalizer:
        """The normaliser restricted to some classes (a stimulus set offering fewer stimuli)."""
        out = RestNormalizer(self.min_windows, self.min_scale)
        out.center_ = self.center_[columns]
        out.scale_ = self.scale_[columns]
        out.n_windows_ = self.n_windows_
        return out


class StreamingRest:
    """Rest z-scores for a stream of windows: fit on the first ``n_initial`` windows, then optionally
    refit every ``refit_every`` windows on the last ``history`` windows.

    The first ``n_initial`` windows are the rest calibration (the user is asked to rest). Refitting
    on *every* later window, labelled or not, tracks a user whose background drifts and replaces
    a 30 s estimate by a minutes-long one; windows where the user attended a stimulus are a
    minority per class (a few percent of a session each), which median and MAD absorb. The
    failure mode is the safe one: a class attended for most of the history gets a larger scale,
    so its z-scores fall and it is selected less readily.
    """

    def __init__(self, n_initial: int, refit_every: int = 0, history: int = 0) -> None:
        if n_initial < 1:
            raise ValueError(f"n_initial must be >= 1, got {n_initial}")
        if refit_every < 0 or (refit_every and history < n_initial):
            raise ValueError(
                f"refit_every must be >= 0 and history >= n_initial ({n_initial}), got {refit_every}, {history}"
            )
        self.n_initial = n_initial
        self.refit_every = refit_every
        self.history = history
        self.normalizer: RestNormalizer | None = None
        self._seen: list[np.ndarray] = []
        self.calibration_z: np.ndarray | None = None
        """z-scores of the calibration windows under the first fit (n_initial, n_classes), once fitted."""
        self._since_fit = 0
        self.refits = 0

    @property
    def fitted(self) -> bool:
        return self.normalizer is not None

    def push(self, scores: np.ndarray) -> np.ndarray | None:
        """Add one window's scores (n_classes,); its z-scores, or ``None`` while calibrating."""
        scores = np.asarray(scores, dtype=float)
        if self.normalizer is None:
            self._seen.append(scores)
            if len(self._seen) >= self.n_initial:
                initial = np.array(self._seen)
                self.normalizer = RestNormalizer().fit(initial)
                self.calibration_z = self.normalizer.transform(initial)
                if not self.refit_every:
                    self._seen = []
            return None
        z = self.normalizer.transform(scores)
        if self.refit_every:
            self._seen.append(scores)
            del self._seen[: max(0, len(self._seen) - self.history)]
            self._since_fit += 1
            if self._since_fit >= self.refit_every:
                self.normalizer = RestNormalizer().fit(np.array(self._seen))
                self._since_fit = 0
                self.refits += 1
        return z


class CombinedRest:
    """Rest z-scores of one decoder, or of several decoders on the same window combined.

    With several parts (e.g. ensemble TRCA and filter-bank CCA), each part is z-scored against
    rest on its own, the parts are summed and divided by ``sqrt(n_parts)``, and that sum is
    z-scored against rest again, so the decision rule sees one z-score per class on the rest
    scale whatever the parts' correlation. Each stage refits as :class:`StreamingRest`.
    """

    def __init__(self, n_parts: int, n_initial: int, refit_every: int = 0, history: int = 0) -> None:
        if n_parts < 1:
            raise ValueError(f"n_parts must be >= 1, got {n_parts}")
        self._parts = [StreamingRest(n_initial, refit_every, history) for _ in range(n_parts)]
        self._combined = StreamingRest(n_initial, refit_every, history) if n_parts > 1 else None

    @property
    def calibrated(self) -> bool:
        return self._parts[-1].fitted and (self._combined is None or self._combined.fitted)

    @property
    def refits(self) -> int:
        return self._parts[0].refits

    def push(self, part_scores: list[np.ndarray]) -> np.ndarray | None:
        """One window's scores from each part; the (combined) z-scores, or ``None`` while calibrating."""
        if len(part_scores) != len(self._parts):
            raise ValueError(f"expected scores of {len(self._parts)} parts, got {len(part_scores)}")
        was_fitted = self._parts[0].fitted
        zs = [part.push(s) for part, s in zip(self._parts, part_scores, strict=True)]
        if self._combined is None:
            return zs[0]
        if not was_fitted:
            if self._parts[0].fitted:  # calibration just ended: fit the combined stage on the same windows
                block = sum(p.calibration_z for p in self._parts if p.calibration_z is not None)
                block = block / np.sqrt(len(self._parts))
                for row in block:
                    self._combined.push(row)
            return None
        combined = sum(z for z in zs if z is not None) / np.sqrt(len(self._parts))
        return self._combined.push(combined)
