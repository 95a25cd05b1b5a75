"""Eye angles that fixate a point whatever the head does: the vestibulo-ocular counter-rotation.

The eye joints of the simulated iCub (:func:`sim.robot.add_eyes`) turn the gaze within the frame
of ``eyes_tilt_link`` (x left, y up, z forward, with the eye joints at zero): first ``eyes_tilt``
about −x (positive looks up), then ``eyes_version`` about the tilted +y (positive looks left), so a
unit gaze direction is ``(sin ν, cos ν sin τ, cos ν cos τ)``. Given that frame as the *measured*
torso and neck put it (forward kinematics of the joint states), the angles towards a point follow
by inverting it: every tick, so the eyes counter-rotate while the head turns and the fixation holds.
"""

from __future__ import annotations

import numpy as np

from sim.robot import EYE_BASELINE_M


def eye_angles_towards(
    point_chest_m: np.ndarray, eyes_origin_chest_m: np.ndarray, eyes_rotation_chest: np.ndarray
) -> np.ndarray:
    """``(eyes_tilt, eyes_version, eyes_vergence)`` [rad] fixating ``point_chest_m`` (3,) [m] from
    the eyes' frame: origin (3,) [m] and rotation (3, 3) (columns x left, y up, z forward) in the
    chest frame. Vergence converges both eyes (baseline 68 mm) on the point's distance."""
    offset = np.asarray(point_chest_m, float) - np.asarray(eyes_origin_chest_m, float)
    distance = float(np.linalg.norm(offset))
    if not distance > 1e-6:
        raise ValueError(f"the fixation point {point_chest_m!r} is at the eyes: no direction to look in")
    d = np.asarray(eyes_rotation_chest, float).T @ (offset / distance)
    tilt = float(np.arctan2(d[1], d[2]))
    version = float(np.arctan2(d[0], np.hypot(d[1], d[2])))
    vergence = float(2.0 * np.arctan2(EYE_BASELINE_M / 2.0, distance))
    return np.array([tilt, version, vergence])


def gaze_direction(eye_angles_rad: np.ndarray, eyes_rotation_chest: np.ndarray) -> np.ndarray:
    """Unit gaze direction (3,) in the chest frame of ``(tilt, version, ...)`` [rad] in the eyes' frame."""
    tilt, version = float(eye_angles_rad[0]), float(eye_angles_rad[1])
    local = np.array([np.sin(version), np.cos(version) * np.sin(tilt), np.cos(version) * np.cos(tilt)])
    return np.asarray(eyes_rotation_chest, float) @ local
