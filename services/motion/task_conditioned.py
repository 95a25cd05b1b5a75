"""Beyond the paper: one model per action kind that serves a partner seated anywhere on the arc.

The task parameter is the partner's seat bearing φ [rad] (from the table centre, positive left).
Per demonstrated seat (S1-S3) the model holds the paper's per-coordinate GMRs over time of

- the wrist in a *task frame* attached to the movement, as in task-parameterised GMMs (Calinon,
  *Intell. Serv. Robot.* 2016), here a single frame: origin at the start, first axis towards the
  goal, third axis as near vertical as it can be, lengths divided by the start-goal distance, so
  ``u = Rᵀ (w − start) / |goal − start|`` is dimensionless and ends near ``(1, 0, 0)``;
- the head's and torso's rotation vectors [rad] in the tangent space about the kind's mean
  orientation (as :mod:`quaternion_regression`).

For a seat between two demonstrated ones the two neighbours' regressions are blended linearly in
φ (durations too), the wrist's task frame is rebuilt on the new goal
(:func:`~services.motion.scene_geometry.human_targets`) and ``u(t)`` mapped back: the path keeps the
demonstrated shape and ends at the new goal; head and torso turn by amounts between the
neighbours'. A joint GMM over ``(t, φ, y)`` was tried first: with only three seats its components
collapse onto the three φ planes (zero variance in φ, no φ-dependence inside a component) and the
wrist missed intermediate goals by 10-24 cm. Outside ``[φ_S3, φ_S1]`` the model would extrapolate
and refuses.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from services.motion import quaternions as Q
from services.motion.actions import Action, ActionKind
from services.motion.demonstrations.demonstration import Demonstration
from services.motion.gmr import NotFittedError
from services.motion.scene_geometry import human_targets, seat_bearing_of_side
from services.motion.trajectory_model import TimeTrajectoryModel


@dataclass(frozen=True)
class ConditionedTrajectory:
    """``time_s`` (n,) [s], ``wrist_m`` (n, 3), ``head_xyzw`` (n, 4) in the torso frame, ``torso_xyzw``
    (n, 4) in the actor frame, for one seat bearing."""

    time_s: np.ndarray
    wrist_m: np.ndarray
    head_xyzw: np.ndarray
    torso_xyzw: np.ndarray


def _task_frame(start: np.ndarray, goal: np.ndarray) -> tuple[np.ndarray, float]:
    """(3, 3) axes (columns) and length [m] of the task frame from ``start`` to ``goal`` (3,) [m]."""
    delta = goal - start
    length = float(np.linalg.norm(delta))
    if length < 1e-6:
        raise ValueError("the movement's start and goal coincide: no task frame")
    e1 = delta / length
    up = np.array([0.0, 0.0, 1.0]) - e1[2] * e1
    e3 = up / np.linalg.norm(up) if np.linalg.norm(up) > 1e-6 else np.array([1.0, 0.0, 0.0])
    return np.column_stack([e1, np.cross(e3, e1), e3]), length


def _to_task_frame(points: np.ndarray, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
    axes, length = _task_frame(start, goal)
    return (points - start) @ axes / length


def _from_task_frame(u: np.ndarray, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
    axes, length = _task_frame(start, goal)
    return start + length * u @ axes.T


def _bearing(d: Demonstration) -> float:
    return float(d.seat_bearing_rad) if np.isfinite(d.seat_bearing_rad) else seat_bearing_of_side(d.action.side)


class TaskConditionedModel:
    """Parameters: ``kind`` (place or give), ``n_components`` per output coordinate, ``random_state``.

    Learned: ``bearings_rad_`` (n_seats,) sorted, ``models_`` (one :class:`TimeTrajectoryModel` of the 9
    coordinates u, head r, torso r per seat), ``durations_s_`` (n_seats,) median durations [s],
    ``mean_head_``, ``mean_torso_`` (4,)."""

    def __init__(self, kind: ActionKind, n_components: int = 4, random_state: int = 0) -> None:
        self.kind = kind
        self.n_components = n_components
        self.random_state = random_state

    def fit(self, demonstrations: Sequence[Demonstration]) -> TaskConditionedModel:
        demos = [d for d in demonstrations if d.action.kind == self.kind]
        by_seat: dict[float, list[Demonstration]] = {}
        for d in demos:
            by_seat.setdefault(round(_bearing(d), 9), []).append(d)
        if len(by_seat) < 2:
            raise ValueError(f"conditioning needs {self.kind} demonstrations at two or more seats, got {len(by_seat)}")
        self.mean_head_ = Q.mean(np.vstack([d.head_xyzw for d in demos]))
        self.mean_torso_ = Q.mean(np.vstack([d.torso_xyzw for d in demos]))
        self.bearings_rad_ = np.array(sorted(by_seat))
        self.models_, durations = [], []
        for bearing in self.bearings_rad_:
            seat = by_seat[float(bearing)]
            values = [
                np.hstack(
                    [
                        _to_task_frame(d.wrist_m, d.wrist_m[0], d.wrist_m[-1]),
                        self._tangent(d.head_xyzw, self.mean_head_),
                        self._tangent(d.torso_xyzw, self.mean_torso_),
                    ]
                )
                for d in seat
            ]
            model = TimeTrajectoryModel(self.n_components, random_state=self.random_state)
            self.models_.append(model.fit([d.time_s for d in seat], values))
            durations.append(float(np.median([d.duration_s for d in seat])))
        self.durations_s_ = np.array(durations)
        return self

    @staticmethod
    def _tangent(q: np.ndarray, mean: np.ndarray) -> np.ndarray:
        q = Q.align_hemisphere(Q.as_quaternions(q), mean)
        return Q.log_map(Q.multiply(Q.conjugate(mean)[None, :], q))

    def trajectory(self, seat_bearing_rad: float, sample_rate_hz: float = 200.0) -> ConditionedTrajectory:
        """The mean movement towards a partner seated at ``seat_bearing_rad`` [rad], from onset (human
        scale, actor frame; the goal from :func:`~services.motion.scene_geometry.human_targets`)."""
        if not hasattr(self, "models_"):
            raise NotFittedError("TaskConditionedModel is not fitted: call fit(demonstrations) first")
        lo, hi = self.bearings_rad_[0], self.bearings_rad_[-1]
        if not lo - 1e-9 <= seat_bearing_rad <= hi + 1e-9:
            raise ValueError(
                f"seat bearing {np.rad2deg(seat_bearing_rad):.1f}° lies outside the demonstrated "
                f"[{np.rad2deg(lo):.1f}°, {np.rad2deg(hi):.1f}°]; the model does not extrapolate"
            )
        upper = int(np.clip(np.searchsorted(self.bearings_rad_, seat_bearing_rad), 1, len(self.bearings_rad_) - 1))
        lower = upper - 1
        weight = (seat_bearing_rad - self.bearings_rad_[lower]) / (
            self.bearings_rad_[upper] - self.bearings_rad_[lower]
        )
        duration = (1 - weight) * self.durations_s_[lower] + weight * self.durations_s_[upper]
        t = np.arange(int(np.floor(duration * sample_rate_hz)) + 1) / sample_rate_hz
        y = (1 - weight) * self.models_[lower].predict(t) + weight * self.models_[upper].predict(t)
        head = Q.multiply(self.mean_head_[None, :], Q.exp_map(y[:, 3:6]))
        torso = Q.multiply(self.mean_torso_[None, :], Q.exp_map(y[:, 6:9]))
        targets = human_targets(Action(self.kind, "centre"), seat_bearing_rad=seat_bearing_rad)
        wrist = _from_task_frame(y[:, :3], targets.object_m, targets.wrist_goal_m)
        return ConditionedTrajectory(t, wrist, head, torso)
