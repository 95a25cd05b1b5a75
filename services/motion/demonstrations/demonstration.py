"""One demonstration of one action: wrist path, head and torso orientation, gaze fixations.

Frames: the *actor frame* is fixed to the actor's seat (origin on the torso's yaw axis at
shoulder height at rest; x forward, towards the table centre; y left; z up). The wrist is in the
actor frame [m]; the torso's orientation is in the actor frame; the head's is in the torso frame
(what the neck joints do). Quaternions ``[x, y, z, w]``. Time [s] from motion onset, uniformly
sampled.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from services.motion import quaternions as Q
from services.motion.actions import Action
from services.motion.gaze_chain import STATES_OF_ACTION, Fixation, check_sequence


class DemonstrationError(ValueError):
    """A demonstration whose arrays disagree in length, hold non-finite values or break the conventions."""


@dataclass(frozen=True, eq=False)
class Demonstration:
    """One recorded (or generated) trial."""

    action: Action
    sample_rate_hz: float
    wrist_m: np.ndarray
    """(n, 3) right wrist in the actor frame [m]."""
    head_xyzw: np.ndarray
    """(n, 4) head orientation in the torso frame."""
    torso_xyzw: np.ndarray
    """(n, 4) torso orientation in the actor frame."""
    fixations: tuple[Fixation, ...]
    trial_id: str = ""
    source: str = "generated"
    goal_m: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    """(3,) the wrist goal of the trial in the actor frame [m] (NaN: unknown)."""
    seat_bearing_rad: float = float("nan")
    """Bearing of the partner's seat from the table centre, positive left [rad] (the task parameter;
    NaN: the side's seat)."""

    def __post_init__(self) -> None:
        if not self.sample_rate_hz > 0:
            raise DemonstrationError(f"sample rate must be positive, got {self.sample_rate_hz} Hz")
        n = len(self.wrist_m)
        shapes = {"wrist_m": (n, 3), "head_xyzw": (n, 4), "torso_xyzw": (n, 4)}
        for name, shape in shapes.items():
            value = getattr(self, name)
            if np.shape(value) != shape or not np.all(np.isfinite(value)):
                raise DemonstrationError(
                    f"demonstration {self.trial_id!r}: {name} must be finite with shape {shape}, got {np.shape(value)}"
                )
        if n < 2:
            raise DemonstrationError(f"demonstration {self.trial_id!r} has {n} samples; need at least 2")
        for name in ("head_xyzw", "torso_xyzw"):
            object.__setattr__(self, name, Q.make_continuous(getattr(self, name)))
        allowed = STATES_OF_ACTION[self.action.kind]
        wrong = sorted({f.target for f in self.fixations} - set(allowed))
        if wrong:
            raise DemonstrationError(
                f"demonstration {self.trial_id!r} ({self.action.key}) fixates {wrong}; {self.action.kind} "
                f"visits only {list(allowed)}"
            )
        check_sequence(self.fixations, f"demonstration {self.trial_id!r}")

    @property
    def time_s(self) -> np.ndarray:
        """(n,) [s] from motion onset."""
        return np.arange(len(self.wrist_m)) / self.sample_rate_hz

    @property
    def duration_s(self) -> float:
        return (len(self.wrist_m) - 1) / self.sample_rate_hz

    def gaze_at(self, t_s: float) -> str:
        """The fixated target at ``t_s`` [s] (``""`` during a saccade or outside the fixations)."""
        for f in self.fixations:
            if f.start_s <= t_s < f.end_s or (t_s == f.end_s == self.fixations[-1].end_s):
                return f.target
        return ""
