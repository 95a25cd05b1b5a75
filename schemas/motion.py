"""Human demonstrations of placing and giving (seed 000), as stored in MCAP files.

A demonstration file lays its trials one after another on one time line (``header.stamp_ns``
is the trial's start on that line plus the time from motion onset). Frames: ``actor`` (fixed to
the actor's seat: origin on the torso's yaw axis at shoulder height, x forward, y left, z up);
the head's orientation is in the torso frame. Quaternions ``[x, y, z, w]``.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from schemas.base import Quaternion, Stamped, Vector3

GazeTargetName = Literal["", "object", "face", "hand", "final"]


class DemonstrationTrial(Stamped):
    """One trial: what was done, where its data come from, how long it lasts (stamp: its onset)."""

    trial_id: str
    action: Literal["place", "give"]
    side: Literal["left", "centre", "right"]
    source: str
    """``generated`` (the seeded generator) or ``motive`` (imported motion capture)."""
    sample_rate_hz: Annotated[float, Field(gt=0)]
    duration_s: Annotated[float, Field(ge=0)]
    goal: Vector3 | None = None
    """The trial's wrist goal in the actor frame [m], if known."""
    seat_bearing_rad: float | None = None
    """Bearing of the partner's seat from the table centre, positive left [rad], if known."""


class HumanPose(Stamped):
    """One frame of a trial: right wrist [m] (actor frame), head (in the torso frame) and torso (in the
    actor frame) orientation, and the gaze target fixated (``""``: none, e.g. during a saccade)."""

    trial_id: str
    wrist: Vector3
    head: Quaternion
    torso: Quaternion
    gaze_target: GazeTargetName = ""


class GazeFixation(Stamped):
    """One fixation of a trial (stamp: its start), on ``target`` for ``duration_s`` [s]."""

    trial_id: str
    target: Literal["object", "face", "hand", "final"]
    duration_s: Annotated[float, Field(gt=0)]


__all__ = ["DemonstrationTrial", "GazeFixation", "HumanPose"]
