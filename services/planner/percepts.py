"""What the planner knows, from the messages it reads (never ``truth/**``).

- the robot's planar pose in ``map`` from ``sim/odom`` (the planar base's encoders; ``odom`` is the
  map's origin: vision's map starts at odometry and SLAM corrects its drift, 0.47 % over 3 m);
- every memorised object (``vision/objects``, map frame): the target of targeted navigation, so it
  need not stay in view (seed 001, IV-A.2);
- the newest detection of each object in the camera frame (``vision/detections``): what the
  interaction uses (IV-B: "we use the output of Object Localization, since it is more accurate"),
  with ``base_T_camera`` from ``sim/tf`` (the encoders) to carry it into the robot (eq. 9);
- the wrist wrench (eq. 10), what each hand holds, the limb controllers' statuses.

Pure: :class:`Percepts` takes decoded messages and answers questions; it imports no bus.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from schemas.base import Pose
from schemas.foxglove import FrameTransforms
from schemas.planner import MotionStatus
from schemas.robot import GraspState, Odometry, Wrench
from schemas.vision import Detections, MemorisedObjects
from services.motion.workspace_map import ICUB_CHEST_IN_BASE_M
from services.planner.geometry import Pose2D

CAMERA_FRAME = "head_camera_optical"
BASE_FRAME = "base"
HAND_FRAME = "r_hand"
"""The right hand's URDF frame; the wrist F/T site (the arm controller's goal point) is its origin."""
PALM_FRAME = "r_palm"
"""In front of the right palm, where a held can's axis lies."""


def pose_matrix(pose: Pose) -> np.ndarray:
    """``pose`` as a homogeneous transform (4, 4) (quaternion ``[x, y, z, w]``)."""
    q, p = pose.orientation, pose.position
    x, y, z, w = q.x, q.y, q.z, q.w
    n = math.sqrt(x * x + y * y + z * z + w * w) or 1.0
    x, y, z, w = x / n, y / n, z / n, w / n
    out = np.eye(4)
    out[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    out[:3, 3] = [p.x, p.y, p.z]
    return out


def planar(matrix: np.ndarray, facing_axis: int = 0) -> Pose2D:
    """The planar pose of a frame (4, 4): its position and the heading of its ``facing_axis``
    (0: x, 2: z, e.g. the HMD marker's z is the user's forward) projected on the floor."""
    axis = matrix[:3, facing_axis]
    return Pose2D(float(matrix[0, 3]), float(matrix[1, 3]), math.atan2(float(axis[1]), float(axis[0])))


def base_to_chest(point_in_base_m: np.ndarray) -> np.ndarray:
    """A base-frame point (3,) [m] in the chest frame at rest (x forward, y left, z up), the frame of
    the arm's wrist goals: the chest origin sits at a fixed offset from the base."""
    return np.asarray(point_in_base_m, float) - ICUB_CHEST_IN_BASE_M


@dataclass(frozen=True)
class Sighting:
    """An object in the camera frame: ``camera_T_object`` (4, 4) at sim time ``stamp_ns``; ``bbox``
    ``[x, y, w, h]`` [px]."""

    camera_T_object: np.ndarray
    stamp_ns: int
    bbox: tuple[float, ...]


FACING_AXIS = {"user_head": 2, "marker": 2, "user_forearm": 0}
"""Which axis of an object's frame says where it faces: the head (the HMD marker's frame) faces
along z; others along x."""


@dataclass
class Percepts:
    robot: Pose2D | None = None
    """The robot base in ``map`` (= ``odom``)."""
    robot_stamp_ns: int = -1
    objects: dict[str, np.ndarray] = field(default_factory=dict)
    """``map_T_object`` (4, 4) of each memorised object."""
    in_view: set[str] = field(default_factory=set)
    sightings: dict[str, Sighting] = field(default_factory=dict)
    base_T_camera: np.ndarray | None = None
    base_T_hand: np.ndarray | None = None
    base_T_palm: np.ndarray | None = None
    wrench_n: dict[str, float] = field(default_factory=dict)
    """‖ᴴF_H‖ [N] of each hand's wrist sensor (the hand's own weight removed by the sim)."""
    holding: dict[str, str] = field(default_factory=dict)
    statuses: dict[str, MotionStatus] = field(default_factory=dict)
    """The newest status per ``goal_id:limb``."""

    # -- feeding ----------------------------------------------------------------------------------
    def on_odometry(self, msg: Odometry) -> None:
        self.robot = planar(pose_matrix(msg.pose))
        self.robot_stamp_ns = msg.header.stamp_ns

    def on_objects(self, msg: MemorisedObjects) -> None:
        self.objects = {o.object_id: pose_matrix(o.pose) for o in msg.objects}
        self.in_view = {o.object_id for o in msg.objects if o.in_view}

    def on_detections(self, msg: Detections) -> None:
        for d in msg.detections:
            self.sightings[d.object_id] = Sighting(pose_matrix(d.pose), msg.header.stamp_ns, tuple(d.bbox))

    def on_transforms(self, msg: FrameTransforms) -> None:
        for t in msg.transforms:
            if t.parent_frame_id != BASE_FRAME:
                continue
            matrix = pose_matrix(Pose(position=t.translation, orientation=t.rotation))
            if t.child_frame_id == CAMERA_FRAME:
                self.base_T_camera = matrix
            elif t.child_frame_id == HAND_FRAME:
                self.base_T_hand = matrix
            elif t.child_frame_id == PALM_FRAME:
                self.base_T_palm = matrix

    def on_wrench(self, msg: Wrench) -> None:
        f = msg.force
        self.wrench_n[msg.hand] = math.sqrt(f.x * f.x + f.y * f.y + f.z * f.z)

    def on_grasp(self, msg: GraspState) -> None:
        self.holding[msg.hand] = msg.holding

    def on_status(self, msg: MotionStatus) -> None:
        self.statuses[f"{msg.goal_id}:{msg.limb}"] = msg

    # -- questions --------------------------------------------------------------------------------
    def target(self, object_id: str) -> Pose2D | None:
        """A memorised object's planar pose in ``map`` (facing where it faces), if vision has one. A
        body part faces where the user faces: the head's (the HMD marker's) heading when known."""
        matrix = self.objects.get(object_id)
        if matrix is None:
            return None
        pose = planar(matrix, FACING_AXIS.get(object_id, 0))
        head = self.objects.get("user_head")
        if object_id.startswith("user_") and head is not None:
            pose = Pose2D(pose.x, pose.y, planar(head, FACING_AXIS["user_head"]).theta)
        return pose

    def seen_within(self, object_id: str, now_ns: int, max_age_s: float) -> bool:
        s = self.sightings.get(object_id)
        return s is not None and 0 <= now_ns - s.stamp_ns <= max_age_s * 1e9

    def in_base(self, object_id: str, offset_in_object_m: np.ndarray | None = None) -> np.ndarray | None:
        """A point of the newest sighting (``offset_in_object_m`` (3,) in the object's frame, default
        its origin) in the robot base frame (3,) [m]: ``base_T_camera · camera_T_object`` (eq. 9)."""
        s = self.sightings.get(object_id)
        if s is None or self.base_T_camera is None:
            return None
        local = np.zeros(3) if offset_in_object_m is None else np.asarray(offset_in_object_m, float)
        point = s.camera_T_object @ np.append(local, 1.0)
        return (self.base_T_camera @ point)[:3]

    def in_base_from_memory(self, object_id: str, offset_in_object_m: np.ndarray | None = None) -> np.ndarray | None:
        """The same point from vision's map memory through the robot's map pose (3,) [m] in base:
        ``(map_T_base)⁻¹ · map_T_object`` (map = odom: z measured from the base frame's height)."""
        matrix = self.objects.get(object_id)
        if matrix is None or self.robot is None:
            return None
        local = np.zeros(3) if offset_in_object_m is None else np.asarray(offset_in_object_m, float)
        x, y, z = (matrix @ np.append(local, 1.0))[:3]
        c, s = math.cos(self.robot.theta), math.sin(self.robot.theta)
        dx, dy = x - self.robot.x, y - self.robot.y
        return np.array([c * dx + s * dy, -s * dx + c * dy, z])

    def hand_point_in_chest(self) -> np.ndarray | None:
        """Where the wrist is now, in the chest frame at rest (3,) [m] (the arm goal's frame)."""
        return None if self.base_T_hand is None else base_to_chest(self.base_T_hand[:3, 3])

    def palm_from_wrist(self) -> np.ndarray:
        """The palm point minus the wrist (3,) [m] in base, as the hand is oriented now (0 if unknown)."""
        if self.base_T_hand is None or self.base_T_palm is None:
            return np.zeros(3)
        return self.base_T_palm[:3, 3] - self.base_T_hand[:3, 3]

    def status(self, goal_id: str, limb: str) -> MotionStatus | None:
        return self.statuses.get(f"{goal_id}:{limb}")
