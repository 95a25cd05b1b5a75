"""A limb controller's report on a goal (``motion/status/{limb}``)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class StatusUpdate:
    """What goes out on ``motion/status/{limb}``."""

    goal_id: str
    state: str
    progress: float = 0.0
    detail: str = ""
