"""Robot state and commands: clock, joints, base, wrist wrenches, grasp."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from schemas.base import Message, Pose, Stamped, Vector3

LimbGroup = Literal["eyes", "head", "torso", "left_arm", "right_arm", "legs"]
LIMB_GROUPS: tuple[LimbGroup, ...] = ("eyes", "head", "torso", "left_arm", "right_arm", "legs")
Hand = Literal["left", "right"]
HANDS: tuple[Hand, ...] = ("left", "right")


class Clock(Stamped):
    """The simulator's clock: ``header.stamp_ns`` *is* sim time. Published every 5 ms (200 Hz),
    right after that instant's joint states, wrenches and ``sim/state``, so a service that loops on
    the clock (``services.ticks``) reads the state of the same instant; transforms, odometry,
    ground truth and grasp states of that instant follow the clock."""

    real_time_factor: Annotated[float, Field(gt=0)] = 1.0
    """Target pace of sim time against wall time (``--rtf``; in lockstep the most it may go)."""
    paused: bool = False
    lockstep: bool = False
    """The clock advances only when every registered lockstep participant has answered
    (``lockstep/ack``) the latest tick on its period: see ``docs/architecture.md#lockstep``."""


class SimState(Stamped):
    """The simulator's full kinematic state, for renderers (``surrogate camera``) in other processes.

    ``qpos`` is MuJoCo's generalised position vector in the simulator's own model order, so it is
    only meaningful with the same scene: ``scene`` names it (the :class:`sim.scene.SceneConfig`
    fields, as JSON values) and ``nq`` its length; a renderer builds that scene and refuses a state
    whose ``nq`` does not match. Mocap bodies (none today) would need their poses here too.
    """

    scene: dict[str, float | int | str | bool]
    nq: Annotated[int, Field(ge=0)]
    qpos: list[float]
    head_velocity_radps: Annotated[list[float], Field(min_length=3, max_length=3)] = [0.0, 0.0, 0.0]
    """Angular velocity of the camera's optical frame in that frame [rad/s] (motion blur)."""
    head_linear_velocity_mps: Annotated[list[float], Field(min_length=3, max_length=3)] = [0.0, 0.0, 0.0]
    """Linear velocity of the camera's optical frame in that frame [m/s] (motion blur)."""

    @model_validator(mode="after")
    def _check_length(self) -> SimState:
        if len(self.qpos) != self.nq:
            raise ValueError(f"nq is {self.nq} but qpos has {len(self.qpos)} values")
        return self


def _check_same_length(owner: str, **columns: list[float] | list[str]) -> None:
    lengths = {name: len(values) for name, values in columns.items() if values}
    if len(set(lengths.values())) > 1:
        raise ValueError(f"{owner}: columns have different lengths {lengths}")


class JointState(Stamped):
    """Measured joint positions [rad], velocities [rad/s] and efforts [N·m], by name."""

    name: list[str]
    position: list[float]
    velocity: list[float] = []
    effort: list[float] = []

    @model_validator(mode="after")
    def _check_columns(self) -> JointState:
        if len(self.position) != len(self.name):
            raise ValueError(f"{len(self.name)} names but {len(self.position)} positions")
        _check_same_length("JointState", name=self.name, velocity=self.velocity, effort=self.effort)
        return self

    def as_dict(self) -> dict[str, float]:
        """Joint name → position [rad]."""
        return dict(zip(self.name, self.position, strict=True))


class JointCommand(Stamped):
    """Position targets [rad] for some joints of one limb group.

    Joints of the group that are not named keep their previous target.
    """

    group: LimbGroup
    name: Annotated[list[str], Field(min_length=1)]
    position: list[float]

    @model_validator(mode="after")
    def _check_columns(self) -> JointCommand:
        if len(self.position) != len(self.name):
            raise ValueError(f"{len(self.name)} names but {len(self.position)} positions")
        if len(set(self.name)) != len(self.name):
            raise ValueError(f"joint names repeat: {self.name}")
        return self


class BaseVelocity(Stamped):
    """Unicycle command for the base (seed 001 eq. 2): forward speed v [m/s], yaw rate ω [rad/s]."""

    linear_mps: float
    angular_radps: float


class Odometry(Stamped):
    """Base pose in the odometry frame and its unicycle twist (frame ``odom``)."""

    pose: Pose
    linear_mps: float
    angular_radps: float


class Wrench(Stamped):
    """External force [N] and torque [N·m] at a wrist sensor, in the hand frame ``header.frame_id``.

    The hand's own weight is removed: an empty, still hand reads zero.
    """

    hand: Hand
    force: Vector3
    torque: Vector3


class GraspCommand(Stamped):
    """Close (``grasp``) or open (``release``) a hand."""

    hand: Hand
    action: Literal["grasp", "release"]


class GraspState(Stamped):
    """What a hand holds, as the simulator's grasp reports it (empty string: nothing)."""

    hand: Hand
    holding: str = ""


__all__ = [
    "HANDS",
    "LIMB_GROUPS",
    "BaseVelocity",
    "Clock",
    "GraspCommand",
    "GraspState",
    "Hand",
    "JointCommand",
    "JointState",
    "LimbGroup",
    "Message",
    "Odometry",
    "SimState",
    "Wrench",
]
