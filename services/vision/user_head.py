"""The user's head and mouth from the marker on the HMD (seed 001: "we use it to derive the human
user head position, thanks to an AR marker placed on the HMD"; the can goes to the mouth).

The HMD is rigid on the head, so head and mouth are fixed offsets in the marker's frame (x to
the marker's right as seen from the front, i.e. the user's left; y up; z out of the marker, the
user's forward). The offsets are derived from the scene's geometry in :mod:`sim.people`:

- marker centre = ``HEAD_CENTRE + (HEAD_RADIUS + HMD_HALF[0] − 0.03 + HMD_HALF[0] + 0.0005, 0,
  0.02)`` in the seat frame (the HMD box sits 3 cm into the head's sphere, 2 cm above its centre;
  the marker plate 0.5 mm in front of the box's face);
- head centre = ``HEAD_CENTRE`` (site ``user_head``);
- mouth = ``HEAD_CENTRE + (HEAD_RADIUS − 0.01, 0, −0.05)`` (site ``user_mouth``; the offset is
  written inline in ``sim.people.add_user``, repeated here and checked against the compiled
  scene by ``tests/test_vision_markers.py``).

On a real user the mouth offset would be measured once per user and HMD.
"""

from __future__ import annotations

import numpy as np

from services.vision.marker_pose import MarkerPose
from sim.people import HEAD_RADIUS, HMD_HALF

_MARKER_FROM_HEAD_SEAT = np.array([HEAD_RADIUS + HMD_HALF[0] - 0.03 + HMD_HALF[0] + 0.0005, 0.0, 0.02])
"""Marker centre minus head centre in the seat frame (x forward, y left, z up) [m]."""
_MOUTH_FROM_HEAD_SEAT = np.array([HEAD_RADIUS - 0.01, 0.0, -0.05])
"""Mouth minus head centre in the seat frame [m] (``sim.people.add_user``'s ``user_mouth`` site)."""
_SEAT_TO_MARKER = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
"""Rows: the marker's x, y, z axes in the seat frame (x = the user's left, y = up, z = forward)."""

HEAD_IN_MARKER_M = _SEAT_TO_MARKER @ (-_MARKER_FROM_HEAD_SEAT)
"""The head centre in the HMD marker's frame (3,) [m]: 2 cm below and 16.6 cm behind the marker."""
MOUTH_IN_MARKER_M = _SEAT_TO_MARKER @ (_MOUTH_FROM_HEAD_SEAT - _MARKER_FROM_HEAD_SEAT)
"""The mouth in the HMD marker's frame (3,) [m]: 7 cm below and 8 cm behind the marker."""


def point_from_marker(marker: MarkerPose, offset_in_marker_m: np.ndarray) -> np.ndarray:
    """A point fixed to the marker at ``offset_in_marker_m`` (3,) [m, marker frame], in the optical
    frame (3,) [m]."""
    return marker.position_m + marker.rotation @ np.asarray(offset_in_marker_m, float)


def head_position(marker: MarkerPose) -> np.ndarray:
    """The user's head centre (3,) [m] in the optical frame (the head turns with the marker, so
    its orientation is the marker's ``rotation``)."""
    return point_from_marker(marker, HEAD_IN_MARKER_M)


def mouth_position(marker: MarkerPose) -> np.ndarray:
    """The user's mouth (3,) [m] in the optical frame."""
    return point_from_marker(marker, MOUTH_IN_MARKER_M)


def offset_covariance(marker: MarkerPose, offset_in_marker_m: np.ndarray) -> np.ndarray:
    """Covariance (3, 3) [m²] of :func:`point_from_marker`: the marker's position covariance plus
    its rotation's lever arm (``p = t + R·o``, ``∂p/∂φ = −[R·o]×`` for a left perturbation φ)."""
    arm = marker.rotation @ np.asarray(offset_in_marker_m, float)
    skew = np.array([[0.0, -arm[2], arm[1]], [arm[2], 0.0, -arm[0]], [-arm[1], arm[0], 0.0]])
    jacobian = np.hstack([np.eye(3), -skew])
    return jacobian @ marker.covariance @ jacobian.T
