"""The baseline's profiles: a Cartesian minimum-jerk trajectory of the end effector (iKin's
Cartesian controller) and a minimum-jerk gaze shift shared by neck and eyes (iKinGazeCtrl).

Minimum jerk (Flash & Hogan, *J. Neurosci.* 1985): between rest states, the path that minimises
``∫ |d³x/dt³|² dt`` is the straight line travelled with ``s(τ) = 10τ³ − 15τ⁴ + 6τ⁵``, ``τ = t/T``;
its jerk cost is ``720 |Δx|² / T⁵``.

Gaze (iKinGazeCtrl's defaults, Pattacini et al., IROS 2010; Roncone et al., RSS 2016): the
fixation point moves with the eyes' trajectory time (0.25 s) and the neck turns towards it with
the neck's (0.75 s); the eyes make up the difference, ``eyes = gaze − neck``, so the gaze arrives
fast and the eyes re-centre as the neck catches up (vestibulo-ocular counter-rotation). The real
controller realises these times with a feedback approximation of minimum jerk; this is the
open-loop profile with the same times. The split assumes the neck can turn all the way; joint
limits are the controller's business.
"""

from __future__ import annotations

import numpy as np

NECK_TRAJECTORY_TIME_S = 0.75
"""iKinGazeCtrl's default ``neck_time`` [s]."""
EYES_TRAJECTORY_TIME_S = 0.25
"""iKinGazeCtrl's default ``eyes_time`` [s]."""


def minimum_jerk_progress(t_s: np.ndarray, duration_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Progress ``s`` (n,) in [0, 1] and its first and second derivatives [1/s], [1/s²] at times
    ``t_s`` (n,) [s] (clamped to ``[0, duration_s]``)."""
    if not duration_s > 0:
        raise ValueError(f"minimum-jerk duration must be positive, got {duration_s} s")
    inside = (np.asarray(t_s, float) > 0) & (np.asarray(t_s, float) < duration_s)
    tau = np.clip(np.asarray(t_s, float) / duration_s, 0.0, 1.0)
    s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    ds = np.where(inside, 30.0 * tau**2 * (1.0 - tau) ** 2 / duration_s, 0.0)
    dds = np.where(inside, 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / duration_s**2, 0.0)
    return s, ds, dds


def minimum_jerk_path(start: np.ndarray, goal: np.ndarray, t_s: np.ndarray, duration_s: float) -> np.ndarray:
    """Points (n, d) of the straight minimum-jerk path from ``start`` (d,) to ``goal`` (d,) (any unit)
    at times ``t_s`` (n,) [s] over ``duration_s`` [s]."""
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    if start.shape != goal.shape or start.ndim != 1:
        raise ValueError(f"start and goal must be points of the same dimension, got {start.shape} and {goal.shape}")
    s, _, _ = minimum_jerk_progress(t_s, duration_s)
    return start[None, :] + s[:, None] * (goal - start)[None, :]


def minimum_jerk_gaze(
    start_rad: np.ndarray,
    goal_rad: np.ndarray,
    t_s: np.ndarray,
    neck_time_s: float = NECK_TRAJECTORY_TIME_S,
    eyes_time_s: float = EYES_TRAJECTORY_TIME_S,
) -> tuple[np.ndarray, np.ndarray]:
    """Neck and eye angles (n, 2) ``(yaw, pitch)`` [rad] of a gaze shift from direction ``start_rad``
    to ``goal_rad`` (2,) (gaze azimuth and elevation in the torso frame, eyes centred at the start)
    at times ``t_s`` (n,) [s]: the neck turns to the goal over ``neck_time_s``, the gaze (neck + eyes)
    arrives over ``eyes_time_s``."""
    if not 0 < eyes_time_s <= neck_time_s:
        raise ValueError(f"need 0 < eyes_time_s <= neck_time_s, got {eyes_time_s} and {neck_time_s}")
    gaze = minimum_jerk_path(start_rad, goal_rad, t_s, eyes_time_s)
    neck = minimum_jerk_path(start_rad, goal_rad, t_s, neck_time_s)
    return neck, gaze - neck
