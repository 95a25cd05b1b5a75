"""The two-fold ambiguity of a planar square's pose, and how to pick the right solution.

The image of a small or distant square is close to an affine view, under which two poses (the
plane tilted towards or away from the camera about the same axis) explain the four corners
almost equally well; IPPE (Collins & Bartoli 2014, "Infinitesimal plane-based pose estimation")
returns both. Two cues decide:

- the depth image's plane normal, when there is one: the solution whose marker z axis (out of
  the marker) is nearer to it wins, whatever the reprojection errors say;
- otherwise the ratio of the two solutions' reprojection errors: above ``min_error_ratio`` the
  better one is taken as unambiguous (ArUco's own rule of thumb); below, it is still taken but
  flagged ambiguous (the caller lowers its confidence).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PoseCandidate:
    """One pose of the marker in the camera optical frame: ``rotation`` (3, 3) (marker axes as
    columns), ``translation_m`` (3,) [m], and its RMS reprojection error [px]."""

    rotation: np.ndarray
    translation_m: np.ndarray
    reprojection_rms_px: float


@dataclass(frozen=True)
class AmbiguityResolution:
    """Which candidate won, ``ambiguous`` if no cue separated them, and by which ``cue``
    (``"depth_normal"``, ``"reprojection"`` or ``"single"``)."""

    chosen: PoseCandidate
    ambiguous: bool
    cue: str


def normal_angle_rad(rotation: np.ndarray, normal: np.ndarray) -> float:
    """Angle [rad] between the marker's z axis (``rotation[:, 2]``) and ``normal`` (3,)."""
    return float(np.arccos(np.clip(rotation[:, 2] @ normal / np.linalg.norm(normal), -1.0, 1.0)))


def resolve_ambiguity(
    candidates: list[PoseCandidate],
    plane_normal: np.ndarray | None,
    min_error_ratio: float = 2.0,
    min_normal_separation_rad: float = np.deg2rad(2.0),
) -> AmbiguityResolution:
    """Pick one of the (one or two) IPPE ``candidates``; ``plane_normal`` (3,) is the depth
    plane's normal in the optical frame facing the camera, or ``None`` without depth.

    The normal decides if the two solutions' z axes differ from it by more than
    ``min_normal_separation_rad``; else the reprojection error ratio decides.
    """
    if not candidates:
        raise ValueError("resolve_ambiguity needs at least one pose candidate, got none")
    ranked = sorted(candidates, key=lambda c: c.reprojection_rms_px)
    if len(ranked) == 1:
        return AmbiguityResolution(ranked[0], ambiguous=False, cue="single")
    best, second = ranked[0], ranked[1]
    if plane_normal is not None:
        angle_best = normal_angle_rad(best.rotation, plane_normal)
        angle_second = normal_angle_rad(second.rotation, plane_normal)
        if abs(angle_best - angle_second) >= min_normal_separation_rad:
            winner = best if angle_best <= angle_second else second
            return AmbiguityResolution(winner, ambiguous=False, cue="depth_normal")
    ratio = second.reprojection_rms_px / max(best.reprojection_rms_px, 1e-9)
    return AmbiguityResolution(best, ambiguous=ratio < min_error_ratio, cue="reprojection")
