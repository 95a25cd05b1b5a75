"""Planar poses in the map frame (x, y [m], heading θ [rad] about +z, counter-clockwise)."""

from __future__ import annotations

import math
from dataclasses import dataclass


def wrap_angle(angle_rad: float) -> float:
    """``angle_rad`` wrapped to [−π, π) [rad]."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class Pose2D:
    """A planar pose: position ``x``, ``y`` [m] and heading ``theta`` [rad] (0 faces the frame's +x).

    Read as a transform ``A_T_B`` (the pose of frame B in frame A), :meth:`compose` chains
    transforms and :meth:`inverse` inverts one.
    """

    x: float
    y: float
    theta: float

    def __post_init__(self) -> None:
        if not all(math.isfinite(v) for v in (self.x, self.y, self.theta)):
            raise ValueError(f"Pose2D needs finite x, y [m] and theta [rad], got {self.x}, {self.y}, {self.theta}")

    def compose(self, other: Pose2D) -> Pose2D:
        """``self ∘ other``: ``other`` (given in this pose's frame) expressed in this pose's parent."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return Pose2D(
            self.x + c * other.x - s * other.y,
            self.y + s * other.x + c * other.y,
            wrap_angle(self.theta + other.theta),
        )

    def inverse(self) -> Pose2D:
        """The parent's pose in this pose's frame."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return Pose2D(-c * self.x - s * self.y, s * self.x - c * self.y, wrap_angle(-self.theta))

    def relative_to(self, other: Pose2D) -> Pose2D:
        """This pose expressed in the frame of ``other`` (both in the same parent frame)."""
        return other.inverse().compose(self)

    def transform_point(self, x: float, y: float) -> tuple[float, float]:
        """A point given in this pose's frame, in the parent frame [m]."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return self.x + c * x - s * y, self.y + s * x + c * y

    def distance_to(self, other: Pose2D) -> float:
        """Euclidean distance between the two positions [m]."""
        return math.hypot(other.x - self.x, other.y - self.y)
