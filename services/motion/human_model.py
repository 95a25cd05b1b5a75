"""The human motion model of seed 000: per action, GMR of wrist, head and torso over time; per
action kind, the gaze chain. Fitted from :class:`~services.motion.demonstrations.demonstration.Demonstration`
lists (generated or imported) and saved by :mod:`services.motion.model_file`.

Time is seconds from motion onset, as in the paper's Figs. 2-3 (no time normalisation): the
model's trajectory lasts the demonstrations' median duration, ``duration_s_[action]``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from services.motion.actions import ACTION_KINDS, Action
from services.motion.demonstrations.demonstration import Demonstration
from services.motion.gaze_chain import STATES_OF_ACTION, GazeChain
from services.motion.gmr import NotFittedError
from services.motion.quaternion_regression import QuaternionTrajectoryModel
from services.motion.trajectory_model import TimeTrajectoryModel


@dataclass(frozen=True)
class ActionModel:
    """The fitted trajectories of one action: wrist [m] in the actor frame, head in the torso frame,
    torso in the actor frame, and how long the action lasts [s]."""

    wrist: TimeTrajectoryModel
    head: QuaternionTrajectoryModel
    torso: QuaternionTrajectoryModel
    duration_s: float


@dataclass(frozen=True)
class ActionTrajectory:
    """Model output sampled at ``time_s`` (n,) [s]: ``wrist_m`` (n, 3), ``head_xyzw`` and
    ``torso_xyzw`` (n, 4), with the wrist's covariance ``wrist_covariance_m2`` (n, 3, 3) [m²]."""

    time_s: np.ndarray
    wrist_m: np.ndarray
    wrist_covariance_m2: np.ndarray
    head_xyzw: np.ndarray
    torso_xyzw: np.ndarray


class HumanMotionModel:
    """Parameters: ``n_components`` per coordinate (4, as the paper), ``random_state``.

    Learned: ``actions_`` (action key → :class:`ActionModel`), ``gaze_chains_`` (``"place"`` /
    ``"give"`` → :class:`GazeChain`), ``n_demonstrations_`` (action key → count), ``sources_``.
    """

    def __init__(self, n_components: int = 4, random_state: int = 0) -> None:
        self.n_components = n_components
        self.random_state = random_state

    def fit(self, demonstrations: Sequence[Demonstration]) -> HumanMotionModel:
        if not demonstrations:
            raise ValueError("need demonstrations to fit the human motion model")
        by_action: dict[str, list[Demonstration]] = {}
        for d in demonstrations:
            by_action.setdefault(d.action.key, []).append(d)
        self.actions_: dict[str, ActionModel] = {}
        for key, demos in sorted(by_action.items()):
            times = [d.time_s for d in demos]
            k, seed = self.n_components, self.random_state
            self.actions_[key] = ActionModel(
                wrist=TimeTrajectoryModel(k, random_state=seed).fit(times, [d.wrist_m for d in demos]),
                head=QuaternionTrajectoryModel(k, random_state=seed).fit(times, [d.head_xyzw for d in demos]),
                torso=QuaternionTrajectoryModel(k, random_state=seed).fit(times, [d.torso_xyzw for d in demos]),
                duration_s=float(np.median([d.duration_s for d in demos])),
            )
        self.gaze_chains_: dict[str, GazeChain] = {}
        for kind in ACTION_KINDS:
            sequences = [list(d.fixations) for d in demonstrations if d.action.kind == kind and d.fixations]
            if sequences:
                self.gaze_chains_[kind] = GazeChain(STATES_OF_ACTION[kind]).fit(sequences)
        self.n_demonstrations_ = {k: len(v) for k, v in sorted(by_action.items())}
        self.sources_ = sorted({d.source for d in demonstrations})
        return self

    def action_model(self, action: Action) -> ActionModel:
        if not hasattr(self, "actions_"):
            raise NotFittedError("HumanMotionModel is not fitted: call fit(demonstrations) or load a model file")
        if action.key not in self.actions_:
            raise KeyError(f"the model has no demonstrations of {action.key!r}; it knows {sorted(self.actions_)}")
        return self.actions_[action.key]

    def trajectory(self, action: Action, sample_rate_hz: float = 200.0) -> ActionTrajectory:
        """The model's mean trajectory of ``action`` from onset to its duration, at ``sample_rate_hz`` [Hz]."""
        model = self.action_model(action)
        t = np.arange(int(np.floor(model.duration_s * sample_rate_hz)) + 1) / sample_rate_hz
        wrist, covariance = model.wrist.predict_with_covariance(t)
        return ActionTrajectory(t, wrist, covariance, model.head.predict(t), model.torso.predict(t))
