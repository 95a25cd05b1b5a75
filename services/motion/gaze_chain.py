"""Gaze fixations as a discrete-time Markov chain over {Object, Face, Hand, Final} (seed 000, IV-B).

One step of the chain is one saccade: the chain is the embedded jump chain of the fixation
sequence (a fixation is followed by a fixation on a *different* target, so the diagonal of the
transition matrix is zero), and each state has its own dwell-time distribution (log-normal: the
fixation durations of natural tasks are right-skewed). Giving visits Object, Face and Hand;
placing visits Object and Final (seed 000: "the actor starts by gazing the Object; [...] if
placing looks at [...] Final; if giving it will switch between the Face [...] or the Hand").

Estimated from demonstrations by counting (the maximum-likelihood estimate of a Markov chain's
transition matrix), dwell times by the mean and standard deviation of their logarithms; the
last fixation of a demonstration is cut by the end of the recording, so it enters the transition
counts as a state visited but not the dwell statistics.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from itertools import pairwise
from typing import Literal

import numpy as np

from services.motion.gmr import NotFittedError

GazeTarget = Literal["object", "face", "hand", "final"]
GAZE_TARGETS: tuple[GazeTarget, ...] = ("object", "face", "hand", "final")
STATES_OF_ACTION: dict[str, tuple[GazeTarget, ...]] = {"give": ("object", "face", "hand"), "place": ("object", "final")}


@dataclass(frozen=True)
class Fixation:
    """Gaze on ``target`` from ``start_s`` to ``end_s`` [s] (time from motion onset)."""

    target: GazeTarget
    start_s: float
    end_s: float

    def __post_init__(self) -> None:
        if self.target not in GAZE_TARGETS:
            raise ValueError(f"gaze target {self.target!r} is not one of {list(GAZE_TARGETS)}")
        if not self.end_s > self.start_s:
            raise ValueError(f"fixation on {self.target} ends at {self.end_s} s, not after its start {self.start_s} s")

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s


def check_sequence(fixations: Sequence[Fixation], name: str = "fixations") -> None:
    """Fixations must follow each other in time without overlap (gaps for saccades are allowed)."""
    for a, b in pairwise(fixations):
        if b.start_s < a.end_s - 1e-9:
            raise ValueError(f"{name}: fixation on {b.target} at {b.start_s} s starts before the previous one ends")


class GazeChain:
    """Markov chain of fixation targets with per-state log-normal dwell times.

    Parameters
    ----------
    states : the targets this chain may visit, e.g. ``STATES_OF_ACTION["give"]``.
    min_dwell_s : shortest fixation a sample may have [s] (the 100 ms floor of visual fixations).

    Learned: ``initial_distribution_`` (n_states,), ``transition_matrix_`` (n_states, n_states),
    rows sum to 1 or are all zero for a state never left; ``dwell_log_mean_``, ``dwell_log_std_``
    (n_states,) [ln s] (NaN for a state with no complete fixation); ``counts_`` (n_states, n_states).
    """

    def __init__(self, states: Sequence[GazeTarget] = GAZE_TARGETS, min_dwell_s: float = 0.1) -> None:
        self.states = tuple(states)
        self.min_dwell_s = min_dwell_s

    def _index(self, target: str) -> int:
        if target not in self.states:
            raise ValueError(f"gaze target {target!r} is not a state of this chain; states: {list(self.states)}")
        return self.states.index(target)

    def fit(self, sequences: Sequence[Sequence[Fixation]]) -> GazeChain:
        """Estimate the chain from fixation sequences (one per demonstration, in time order)."""
        if not sequences or any(len(s) == 0 for s in sequences):
            raise ValueError("need one or more non-empty fixation sequences")
        n = len(self.states)
        counts, first = np.zeros((n, n)), np.zeros(n)
        dwell: list[list[float]] = [[] for _ in range(n)]
        for k, seq in enumerate(sequences):
            check_sequence(seq, f"sequence {k}")
            idx = [self._index(f.target) for f in seq]
            first[idx[0]] += 1
            for a, b in pairwise(idx):
                if a == b:
                    raise ValueError(f"sequence {k} repeats {self.states[a]!r} twice in a row; merge such fixations")
                counts[a, b] += 1
            for f, i in zip(seq[:-1], idx[:-1], strict=True):
                dwell[i].append(f.duration_s)
        totals = counts.sum(axis=1, keepdims=True)
        self.counts_ = counts
        self.transition_matrix_ = np.divide(counts, totals, out=np.zeros_like(counts), where=totals > 0)
        self.initial_distribution_ = first / first.sum()
        logs = [np.log(d) if d else np.array([]) for d in dwell]
        self.dwell_log_mean_ = np.array([lg.mean() if lg.size else np.nan for lg in logs])
        self.dwell_log_std_ = np.array([lg.std() if lg.size > 1 else (0.0 if lg.size else np.nan) for lg in logs])
        return self

    def sample(self, duration_s: float, rng: np.random.Generator) -> list[Fixation]:
        """A fixation sequence covering ``[0, duration_s]`` [s]; the last fixation is held to the end."""
        if not hasattr(self, "transition_matrix_"):
            raise NotFittedError("GazeChain is not fitted: call fit(sequences) first")
        if duration_s <= 0:
            raise ValueError(f"duration_s must be positive, got {duration_s}")
        state = int(rng.choice(len(self.states), p=self.initial_distribution_))
        out: list[Fixation] = []
        start = 0.0
        while True:
            row = self.transition_matrix_[state]
            mu, sigma = self.dwell_log_mean_[state], self.dwell_log_std_[state]
            if row.sum() == 0 or not np.isfinite(mu):  # absorbing: hold to the end
                out.append(Fixation(self.states[state], start, duration_s))
                return out
            dwell = max(self.min_dwell_s, float(np.exp(mu + sigma * rng.standard_normal())))
            if start + dwell >= duration_s:
                out.append(Fixation(self.states[state], start, duration_s))
                return out
            out.append(Fixation(self.states[state], start, start + dwell))
            start += dwell
            state = int(rng.choice(len(self.states), p=row))

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The learned state as arrays (for the model file)."""
        if not hasattr(self, "transition_matrix_"):
            raise NotFittedError("GazeChain is not fitted")
        return {
            "states": np.array(self.states),
            "min_dwell_s": np.array(self.min_dwell_s),
            "initial_distribution": self.initial_distribution_,
            "transition_matrix": self.transition_matrix_,
            "dwell_log_mean": self.dwell_log_mean_,
            "dwell_log_std": self.dwell_log_std_,
            "counts": self.counts_,
        }

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> GazeChain:
        """Inverse of :meth:`to_arrays`; checks the shapes."""
        states = tuple(str(s) for s in arrays["states"])
        chain = cls(states, float(arrays["min_dwell_s"]))  # type: ignore[arg-type]
        n = len(states)
        shapes = {k: np.shape(arrays[k]) for k in ("initial_distribution", "transition_matrix", "dwell_log_mean")}
        if shapes != {"initial_distribution": (n,), "transition_matrix": (n, n), "dwell_log_mean": (n,)}:
            raise ValueError(f"gaze chain arrays have inconsistent shapes for {n} states: {shapes}")
        unknown = [s for s in states if s not in GAZE_TARGETS]
        if unknown:
            raise ValueError(f"gaze chain states {unknown} are not gaze targets {list(GAZE_TARGETS)}")
        chain.initial_distribution_ = np.asarray(arrays["initial_distribution"], float)
        chain.transition_matrix_ = np.asarray(arrays["transition_matrix"], float)
        chain.dwell_log_mean_ = np.asarray(arrays["dwell_log_mean"], float)
        chain.dwell_log_std_ = np.asarray(arrays["dwell_log_std"], float)
        chain.counts_ = np.asarray(arrays["counts"], float)
        return chain
