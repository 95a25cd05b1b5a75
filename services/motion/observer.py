"""An observer that names the action (one of six) from the start of a movement: legibility, measured.

Trained on human demonstrations. For each action it learns, over time from motion onset, the
mean and variance of what an onlooker sees (right wrist position [m] in the actor frame, head
yaw and pitch in the actor frame [rad]: the torso's turn plus the neck's) with a per-coordinate
GMR (:class:`~services.motion.trajectory_model.TimeTrajectoryModel`), and the probability of each
gaze target in 0.1 s bins (Laplace-smoothed counts). Given the first part of a movement it scores
each action by the log-likelihood of the samples seen so far (at ``rate_hz``, samples treated as
independent: the posterior is overconfident, the ranking is what counts) and names the best.
Robot motion is scored after mapping its wrist into the human's workspace
(:class:`~services.motion.workspace_map.WorkspaceMap`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from services.motion import quaternions as Q
from services.motion.actions import Action
from services.motion.demonstrations.demonstration import Demonstration
from services.motion.gaze_chain import GAZE_TARGETS
from services.motion.gmr import NotFittedError
from services.motion.trajectory_model import TimeTrajectoryModel

GAZE_BIN_S = 0.1


@dataclass(frozen=True)
class Observation:
    """What the observer sees of one movement: ``time_s`` (n,) [s] from onset, ``wrist_m`` (n, 3)
    (human scale, actor frame), ``head_yaw_pitch_rad`` (n, 2) (head in the actor frame), ``gaze``
    (n,) target names (``""``: unknown)."""

    time_s: np.ndarray
    wrist_m: np.ndarray
    head_yaw_pitch_rad: np.ndarray
    gaze: tuple[str, ...]

    @classmethod
    def from_demonstration(cls, d: Demonstration) -> Observation:
        head_world = Q.multiply(d.torso_xyzw, d.head_xyzw)
        ypr = Q.to_euler_ypr(head_world)
        return cls(d.time_s, d.wrist_m, ypr[:, :2], tuple(d.gaze_at(float(t)) for t in d.time_s))

    def features(self) -> np.ndarray:
        return np.hstack([self.wrist_m, self.head_yaw_pitch_rad])


class ActionObserver:
    """Parameters: ``n_components`` of each per-coordinate GMR, ``rate_hz`` at which samples are
    scored, ``use_gaze``. Learned: ``actions_`` (list of :class:`Action`), ``models_`` (one
    :class:`TimeTrajectoryModel` per action), ``gaze_log_prob_`` (n_actions, n_bins, 4)."""

    def __init__(self, n_components: int = 4, rate_hz: float = 20.0, use_gaze: bool = True) -> None:
        self.n_components = n_components
        self.rate_hz = rate_hz
        self.use_gaze = use_gaze

    def fit(self, demonstrations: Sequence[Demonstration]) -> ActionObserver:
        by_action: dict[Action, list[Observation]] = {}
        for d in demonstrations:
            by_action.setdefault(d.action, []).append(Observation.from_demonstration(d))
        if len(by_action) < 2:
            raise ValueError(f"the observer needs demonstrations of two or more actions, got {len(by_action)}")
        self.actions_ = sorted(by_action)
        self.models_ = [
            TimeTrajectoryModel(self.n_components).fit([o.time_s for o in obs], [o.features() for o in obs])
            for obs in (by_action[a] for a in self.actions_)
        ]
        longest = max(float(o.time_s[-1]) for obs in by_action.values() for o in obs)
        n_bins = int(np.ceil(longest / GAZE_BIN_S)) + 1
        counts = np.ones((len(self.actions_), n_bins, len(GAZE_TARGETS)))  # Laplace smoothing
        for i, a in enumerate(self.actions_):
            for o in by_action[a]:
                for t, g in zip(o.time_s, o.gaze, strict=True):
                    if g:
                        counts[i, int(t / GAZE_BIN_S), GAZE_TARGETS.index(g)] += 1  # type: ignore[arg-type]
        self.gaze_log_prob_ = np.log(counts / counts.sum(axis=2, keepdims=True))
        return self

    def log_likelihoods(self, observation: Observation, until_s: float) -> np.ndarray:
        """(n_actions,) log-likelihood of the observation's samples up to ``until_s`` [s] under each action."""
        if not hasattr(self, "models_"):
            raise NotFittedError("ActionObserver is not fitted: call fit(demonstrations) first")
        step = max(1, round(1.0 / (self.rate_hz * float(np.median(np.diff(observation.time_s))))))
        keep = np.nonzero(observation.time_s <= until_s + 1e-9)[0][::step]
        if keep.size == 0:
            raise ValueError(f"no samples up to {until_s} s (the observation starts at {observation.time_s[0]} s)")
        t, x = observation.time_s[keep], observation.features()[keep]
        out = np.zeros(len(self.actions_))
        for i, model in enumerate(self.models_):
            mean, covariance = model.predict_with_covariance(t)
            variance = np.diagonal(covariance, axis1=1, axis2=2)
            out[i] = -0.5 * np.sum((x - mean) ** 2 / variance + np.log(2 * np.pi * variance))
            if self.use_gaze:
                bins = np.minimum((t / GAZE_BIN_S).astype(int), self.gaze_log_prob_.shape[1] - 1)
                for b, k in zip(bins, keep, strict=True):
                    g = observation.gaze[k]
                    if g:
                        out[i] += self.gaze_log_prob_[i, b, GAZE_TARGETS.index(g)]  # type: ignore[arg-type]
        return out

    def predict(self, observation: Observation, until_s: float) -> Action:
        """The action the observer names after seeing the movement up to ``until_s`` [s]."""
        scores = self.log_likelihoods(observation, until_s)
        return self.actions_[int(np.argmax(scores))]

    def earliest_correct_fraction(self, observation: Observation, truth: Action, step: float = 0.05) -> float:
        """The smallest fraction of the movement after which the observer names ``truth`` and keeps
        naming it to the end (1.0 if it never settles on it; NaN never happens)."""
        duration = float(observation.time_s[-1])
        fractions = np.arange(step, 1.0 + 1e-9, step)
        right = [self.predict(observation, f * duration) == truth for f in fractions]
        for i in range(len(fractions)):
            if all(right[i:]):
                return float(fractions[i])
        return 1.0
