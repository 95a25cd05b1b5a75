"""Human wrist paths mapped into the iCub's workspace, and paths compared in normalised coordinates.

A human arm reaches about twice as far as the iCub's, so wrist paths cannot be compared in
metres. Both are expressed in *normalised coordinates*: the offset from the arm's own shoulder
divided by the arm's own length (shoulder to wrist, fully extended),
``u = (p − p_shoulder) / L_arm`` (dimensionless; ``|u| = 1`` is the edge of the reach). A human
path goes to the robot by equal normalised coordinates, ``p_robot = s_robot + L_robot · u``: a
uniform scaling by ``L_robot / L_human`` about the shoulders. Points are in the actor's chest
frame (origin on the torso's yaw axis at shoulder height; x forward, y left, z up) [m].

The iCub's figures were measured on the model ``sim`` builds (``icub-models`` iCubGazeboV2_5,
zero posture): right shoulder (r_shoulder_1) 0.120 m to the right of the torso yaw axis and
0.008 m in front of it at 0.175 m above the base frame, upper arm 0.159 m, forearm to the
wrist 0.143 m (``tests/test_motion_workspace.py`` re-measures them). The human's are a 1.75 m
adult's from Winter's anthropometric table (*Biomechanics and Motor Control of Human Movement*,
upper arm 0.186 H, forearm 0.146 H), shoulder 0.20 m from the midline.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

ICUB_CHEST_IN_BASE_M = np.array([0.005, 0.0, 0.175])
"""The iCub's chest frame origin in its base frame (``base_frame`` site) [m]."""
ICUB_RIGHT_SHOULDER_M = np.array([0.008, -0.120, 0.0])
"""The iCub's right shoulder in its chest frame [m]."""
ICUB_ARM_LENGTH_M = 0.301
"""The iCub's shoulder-to-wrist length, arm extended [m] (0.159 upper arm + 0.143 forearm)."""
HUMAN_HEIGHT_M = 1.75
HUMAN_ARM_LENGTH_M = (0.186 + 0.146) * HUMAN_HEIGHT_M
"""A 1.75 m adult's shoulder-to-wrist length [m] (Winter's segment proportions): 0.581 m."""
HUMAN_RIGHT_SHOULDER_M = np.array([0.0, -0.20, 0.0])
"""The human actor's right shoulder in the chest frame [m]."""


def _points(p: np.ndarray, name: str) -> np.ndarray:
    arr = np.asarray(p, dtype=float)
    if arr.ndim not in (1, 2) or arr.shape[-1] != 3 or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite points of shape (3,) or (n, 3) [m], got shape {np.shape(p)}")
    return arr


@dataclass(frozen=True)
class WorkspaceMap:
    """Normalised coordinates of a human's and a robot's right arm (defaults: the iCub and a 1.75 m adult)."""

    human_shoulder_m: tuple[float, float, float] = tuple(HUMAN_RIGHT_SHOULDER_M)  # type: ignore[assignment]
    human_arm_length_m: float = HUMAN_ARM_LENGTH_M
    robot_shoulder_m: tuple[float, float, float] = tuple(ICUB_RIGHT_SHOULDER_M)  # type: ignore[assignment]
    robot_arm_length_m: float = ICUB_ARM_LENGTH_M

    def __post_init__(self) -> None:
        if not (self.human_arm_length_m > 0 and self.robot_arm_length_m > 0):
            raise ValueError(
                f"arm lengths must be positive, got human {self.human_arm_length_m} m, robot {self.robot_arm_length_m} m"
            )

    @property
    def scale(self) -> float:
        """Robot length per human length, ``L_robot / L_human``."""
        return self.robot_arm_length_m / self.human_arm_length_m

    def human_to_normalised(self, points_m: np.ndarray) -> np.ndarray:
        """Normalised coordinates (same shape) of human wrist points (3,) or (n, 3) [m]."""
        return (_points(points_m, "human points") - np.asarray(self.human_shoulder_m)) / self.human_arm_length_m

    def robot_to_normalised(self, points_m: np.ndarray) -> np.ndarray:
        """Normalised coordinates (same shape) of robot wrist points (3,) or (n, 3) [m]."""
        return (_points(points_m, "robot points") - np.asarray(self.robot_shoulder_m)) / self.robot_arm_length_m

    def normalised_to_robot(self, normalised: np.ndarray) -> np.ndarray:
        """Robot points [m] (same shape) of normalised coordinates (3,) or (n, 3)."""
        return np.asarray(self.robot_shoulder_m) + self.robot_arm_length_m * _points(normalised, "normalised points")

    def normalised_to_human(self, normalised: np.ndarray) -> np.ndarray:
        """Human points [m] (same shape) of normalised coordinates (3,) or (n, 3)."""
        return np.asarray(self.human_shoulder_m) + self.human_arm_length_m * _points(normalised, "normalised points")

    def human_to_robot(self, points_m: np.ndarray) -> np.ndarray:
        """The robot's wrist points [m] for human wrist points (3,) or (n, 3) [m]."""
        return self.normalised_to_robot(self.human_to_normalised(points_m))

    def robot_to_human(self, points_m: np.ndarray) -> np.ndarray:
        """The human wrist points [m] equivalent to robot wrist points (3,) or (n, 3) [m]."""
        return self.normalised_to_human(self.robot_to_normalised(points_m))

    def path_error(self, robot_path_m: np.ndarray, human_path_m: np.ndarray) -> float:
        """RMS over samples of ``|u_robot(t) − u_human(t)|`` (fraction of arm length) for paths (n, 3)
        [m] on the same time base (0.05 is 5 % of the arm's length)."""
        a, b = self.robot_to_normalised(robot_path_m), self.human_to_normalised(human_path_m)
        if a.shape != b.shape or a.ndim != 2:
            raise ValueError(f"paths must be (n, 3) on the same time base, got {a.shape} and {b.shape}")
        return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1))))
