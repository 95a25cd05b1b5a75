"""Where the planner points the head and the eyes in each state (``look`` goals).

With the head at rest the camera looks level, so the can on the desk (about 60° below the axis
from the drink's start, ``sim.layout.DRINK_START``) and the forearm from M* are out of view, and the planner offers only what vision has
seen. Each state therefore names a point to look at, in the chest frame at rest (the limb
controllers' goal frame, :mod:`services.limbs.look`):

| state | looks at |
|---|---|
| ``object_manipulation``, ``grasping`` | the can from vision's memory, else a scan of the desk in front (:data:`DESK_SEARCH_IN_BASE_M`) |
| ``directional_navigation``, ``halted`` | level ahead (:data:`LEVEL_IN_CHEST_M`): the marker is searched while the user steers |
| ``body_parts``, ``targeted_navigation`` | the task's body part (the head for drink, the forearm for raise-arm, or 0.4 m below the head until vision has it) from memory |
| ``giving`` | the user's head (the mouth is under the marker) |
| ``touching`` … ``returning`` | the user's forearm |
| ``done``, ``failed`` | nothing new (the last look is held) |

Remembered points are map poses carried into the robot through odometry, so they move as the base
moves: :class:`GazeDirector` sends a new goal when the point moved more than ``resend_m`` since
the last one and at least ``min_period_s`` has passed, or at once when the state changes. It
never reads ground truth; the desk search point is the task's stance geometry (the can stands on
the desk in front of the robot's start), not the can's position.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.planner.percepts import Percepts, base_to_chest

DESK_SEARCH_IN_BASE_M = (
    np.array([0.30, -0.10, -0.03]),
    np.array([0.30, -0.22, -0.03]),
    np.array([0.30, 0.02, -0.03]),
)
"""Where the can is searched for on the desk before vision has it (base frame [m]: 0.30 m ahead of
the drink's start, centre, right and left, at a can's mid-height, 9 cm above the desktop), each
looked at for ``search_dwell_s`` in turn. Rendered views from seeded-like starts (±5 cm, ±17°)
detect the can from the first point in 5 of 6 starts."""
SEARCH_DWELL_S = 2.0
LEVEL_IN_CHEST_M = np.array([3.0, 0.0, 0.17])
"""Level ahead, at the eyes' height (chest frame [m]): the head's rest direction."""
FOREARM_BELOW_HEAD_M = 0.40
"""Where to look for the forearm before vision has it: this far below the head (the seated user's
forearm rests on the armrest 0.45 m below the head centre, beside the lap)."""
FOREARM_STATES = ("touching", "closing", "lifting", "holding", "lowering", "returning")
BODY_PART_OF_TASK = {"drink": "user_head", "raise_arm": "user_forearm"}


@dataclass(frozen=True)
class LookGoal:
    """A look goal to send: ``point_in_chest_m`` (3,) [m] and why (the state and what is looked at)."""

    point_in_chest_m: tuple[float, float, float]
    looking_at: str


def look_target(state: str, task: str, percepts: Percepts, now_s: float = 0.0) -> tuple[str, np.ndarray] | None:
    """What to look at in ``state`` at ``now_s`` [s of sim time] and its point (3,) [m] in the chest
    frame (``None``: keep the last)."""
    if state in ("object_manipulation", "grasping"):
        can = percepts.in_base_from_memory("can")
        if can is not None:
            return "can", base_to_chest(can)
        k = int(now_s // SEARCH_DWELL_S) % len(DESK_SEARCH_IN_BASE_M)
        return f"desk {k}", base_to_chest(DESK_SEARCH_IN_BASE_M[k])
    if state in ("directional_navigation", "halted"):
        return "level", LEVEL_IN_CHEST_M.copy()
    if state in ("body_parts", "targeted_navigation"):
        part = BODY_PART_OF_TASK.get(task, "user_head")
    elif state == "giving":
        part = "user_head"
    elif state in FOREARM_STATES:
        part = "user_forearm"
    else:
        return None
    point = percepts.in_base_from_memory(part)
    if point is None and part == "user_forearm":  # not seen yet: below the head, where it rests
        head = percepts.in_base_from_memory("user_head")
        if head is not None:
            return "below the head", base_to_chest(head - np.array([0.0, 0.0, FOREARM_BELOW_HEAD_M]))
    return (part, base_to_chest(point)) if point is not None else None


class GazeDirector:
    """Turns the state into look goals, sent on change and as the remembered point moves."""

    def __init__(self, task: str, resend_m: float = 0.03, min_period_s: float = 0.5) -> None:
        self.task = task
        self.resend_m = resend_m
        self.min_period_s = min_period_s
        self._sent: np.ndarray | None = None
        self._sent_key = ("", "")
        self._sent_s = -np.inf

    def update(self, now_s: float, state: str, percepts: Percepts) -> LookGoal | None:
        found = look_target(state, self.task, percepts, now_s)
        if found is None:
            return None
        name, point = found
        key = (state, name)
        if self._sent is not None and key == self._sent_key:
            moved = float(np.linalg.norm(point - self._sent))
            if moved <= self.resend_m or now_s - self._sent_s < self.min_period_s:
                return None
        self._sent, self._sent_key, self._sent_s = point, key, now_s
        return LookGoal((float(point[0]), float(point[1]), float(point[2])), name)
