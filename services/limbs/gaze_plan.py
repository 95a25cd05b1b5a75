"""Where the eyes look over a goal: fixation points joined by saccades (human-like) or by the
minimum-jerk gaze of iKinGazeCtrl (baseline).

Points are in the chest frame [m]; what the eyes do to look at them is :mod:`services.limbs.vor`'s.
A human-like shift moves the fixation point from one target to the next with the main-sequence
profile of its angular amplitude (seen from ``eyes_chest_m``); the baseline's moves it with a
minimum-jerk profile over the eyes' trajectory time (0.25 s).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from services.motion.gaze_chain import Fixation
from services.motion.minimum_jerk import EYES_TRAJECTORY_TIME_S, minimum_jerk_progress
from services.motion.saccade import SaccadeProfile
from services.motion.scene_geometry import ActionTargets


def gaze_points(
    fixations: Sequence[Fixation],
    targets: ActionTargets,
    time_s: np.ndarray,
    eyes_chest_m: np.ndarray,
    style: str,
) -> np.ndarray:
    """Fixation points (n, 3) [m] at ``time_s`` (n,) [s from onset] for ``style`` ``human_like``
    (main-sequence saccades) or ``minimum_jerk`` (iKinGazeCtrl's eyes time)."""
    if style not in ("human_like", "minimum_jerk"):
        raise ValueError(f"gaze style {style!r} is not one of ['human_like', 'minimum_jerk']")
    if not fixations:
        raise ValueError("a gaze plan needs at least one fixation")
    t = np.asarray(time_s, float)
    points = np.tile(targets.point_of(fixations[0].target), (len(t), 1))
    eyes = np.asarray(eyes_chest_m, float)
    for f in fixations[1:]:
        after = t >= f.start_s
        if not np.any(after):
            continue
        start = points[np.argmax(after)].copy()
        goal = targets.point_of(f.target)
        a, b = start - eyes, goal - eyes
        cos = np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b))
        amplitude = float(np.arccos(np.clip(cos, -1.0, 1.0)))
        since = t[after] - f.start_s
        if style == "human_like":
            saccade = SaccadeProfile.from_main_sequence(amplitude)
            progress = saccade.position(since) / amplitude if amplitude > 0 else np.ones_like(since)
        else:
            progress, _, _ = minimum_jerk_progress(since, EYES_TRAJECTORY_TIME_S)
        points[after] = start[None, :] + progress[:, None] * (goal - start)[None, :]
    return points
