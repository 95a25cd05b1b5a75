"""``surrogate planner --task drink``: the task state machine of seed 001 on the bus.

Reads ``bci/intent`` (the user's selections), ``vision/detections`` and ``vision/objects`` (what
vision sees now, and its map memory), ``sim/odom`` (the planar base's pose), ``sim/tf`` (the
encoders: camera and hand in the base), ``sim/wrench/right``, ``sim/grasp/right`` and
``motion/status/right_arm``; never ``truth/**`` (its bus role is ``service``, which may not).
Every ``--period-s`` of sim time (a lockstep participant, ``planner``) it runs one
:class:`~services.planner.node.PlannerNode` tick and publishes ``planner/state`` (on change and
once a second: state, display, offer, reason), ``planner/base_velocity`` (every tick; the walking
controller applies it at the end of the step), ``motion/goal/right_arm``, ``cmd/grasp``, and the
``look`` goals of :mod:`services.planner.gaze` on ``motion/goal/head`` and ``motion/goal/eyes``.
"""

from __future__ import annotations

import logging
import sys
import threading
from dataclasses import replace

from pydantic import BaseModel, ConfigDict, Field, field_validator

from schemas.base import Pose, Vector3
from schemas.bci import Intent
from schemas.foxglove import FrameTransforms
from schemas.planner import MotionGoal, MotionStatus, PlannerState
from schemas.robot import BaseVelocity, GraspCommand, GraspState, LimbGroup, Odometry, Wrench
from schemas.vision import Detections, MemorisedObjects
from services.bus_api import Bus
from services.planner.arm_sequences import ArmParams
from services.planner.executor import Executor
from services.planner.gaze import LookGoal
from services.planner.node import PlannerNode, TickOutput
from services.planner.targeted import params_for
from services.planner.task_machine import TaskMachine
from services.runtime import service_main
from services.ticks import ticks

log = logging.getLogger("surrogate.planner")
ARM_GROUP = "right_arm"
LOOK_GROUPS: tuple[LimbGroup, ...] = ("head", "eyes")
HAND = "right"


class PlannerConfig(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    task: str = Field(default="drink", description="drink or raise_arm (seed 001, V)")
    period_s: float = Field(default=0.1, gt=0, le=0.7, description="control period [s of sim time]")
    comfort_radius_m: float | None = Field(
        default=None, gt=0, description="R of Γ round the user's head [m] (default: the iCub's, docs/planner.md)"
    )
    desired_distance_m: float | None = Field(
        default=None, gt=0, description="distance of M* from the task's body part [m] (default: the iCub's)"
    )
    selection_timeout_s: float = Field(default=90.0, gt=0, description="no selection this long: bci_timeout [s]")
    touch_force_n: float = Field(default=ArmParams().touch_force_n, gt=0, description="τF of eq. (10) [N]")
    state_period_s: float = Field(default=1.0, gt=0, description="republish planner/state this often [s]")

    @field_validator("task")
    @classmethod
    def _known_task(cls, value: str) -> str:
        if value not in ("drink", "raise_arm"):
            raise ValueError(f"task {value!r}: choose 'drink' or 'raise_arm'")
        return value


def run(bus: Bus, cfg: PlannerConfig, stop: threading.Event) -> None:
    target = "user_head" if cfg.task == "drink" else "user_forearm"
    params = params_for(target)
    params = replace(
        params,
        comfort_radius_m=cfg.comfort_radius_m or params.comfort_radius_m,
        desired_distance_m=cfg.desired_distance_m or params.desired_distance_m,
    )
    targeted = {target: params}
    machine = TaskMachine(cfg.task, selection_timeout_s=cfg.selection_timeout_s)  # type: ignore[arg-type]
    node = PlannerNode(machine, Executor(targeted, ArmParams(touch_force_n=cfg.touch_force_n)))
    p = node.percepts
    subs = {
        "intent": bus.subscribe("bci/intent"),
        "detections": bus.subscribe("vision/detections"),
        "objects": bus.subscribe("vision/objects"),
        "odom": bus.subscribe("sim/odom"),
        "tf": bus.subscribe("sim/tf"),
        "wrench": bus.subscribe("sim/wrench/{hand}", HAND),
        "grasp": bus.subscribe("sim/grasp/{hand}", HAND),
        "status": bus.subscribe("motion/status/{limb}", ARM_GROUP),
    }
    state_pub, velocity_pub = bus.publisher("planner/state"), bus.publisher("planner/base_velocity")
    goal_pub, grasp_pub = bus.publisher("motion/goal/{limb}", ARM_GROUP), bus.publisher("cmd/grasp")
    look_pubs = [bus.publisher("motion/goal/{limb}", group) for group in LOOK_GROUPS]
    looks = 0
    next_state_ns = 0
    log.info("planner for %s: Γ R = %.2f m round the head, M* %.2f m %s of the %s", cfg.task,
             params.comfort_radius_m, params.desired_distance_m, params.side, target)  # fmt: skip
    try:
        for tick in ticks(bus, cfg.period_s, stop, participant="planner"):
            for item in subs["intent"].drain():
                assert isinstance(item.message, Intent)
                node.intents.append(item.message)
            for item in subs["status"].drain():
                assert isinstance(item.message, MotionStatus)
                p.on_status(item.message)
            _feed_latest(subs, node)
            out = node.tick(tick.stamp_ns)
            _publish(
                out,
                tick.stamp_ns,
                state_pub,
                velocity_pub,
                goal_pub,
                grasp_pub,
                force_state=tick.stamp_ns >= next_state_ns,
            )
            if out.look is not None:
                looks += 1
                _publish_look(out.look, f"look-{looks}", tick.stamp_ns, look_pubs)
            if out.state_changed or tick.stamp_ns >= next_state_ns:
                next_state_ns = tick.stamp_ns + int(cfg.state_period_s * 1e9)
    finally:
        for sub in subs.values():
            sub.close()


def _feed_latest(subs: dict, node: PlannerNode) -> None:  # type: ignore[type-arg]
    p = node.percepts
    for item in subs["detections"].drain():
        assert isinstance(item.message, Detections)
        p.on_detections(item.message)
    for name, handler, model in (
        ("objects", p.on_objects, MemorisedObjects),
        ("odom", p.on_odometry, Odometry),
        ("tf", p.on_transforms, FrameTransforms),
        ("wrench", p.on_wrench, Wrench),
        ("grasp", p.on_grasp, GraspState),
    ):
        latest = subs[name].latest()
        if latest is not None:
            assert isinstance(latest.message, model)
            handler(latest.message)  # type: ignore[arg-type]


def _publish(out: TickOutput, now_ns: int, state_pub, velocity_pub, goal_pub, grasp_pub, force_state: bool) -> None:  # type: ignore[no-untyped-def]
    t = out.transition
    if out.state_changed or force_state:
        if out.state_changed:
            log.info("state %s (%s: %s) %s%s", t.state, t.display, ", ".join(t.offer), t.detail,
                     f" reason {t.reason}" if t.reason else "")  # fmt: skip
        fields = t.planner_state_fields()
        state_pub.publish(PlannerState(header=state_pub.header(now_ns, "map"), phase=out.phase, **fields))  # type: ignore[arg-type]
    if out.velocity is not None:
        velocity_pub.publish(BaseVelocity(header=velocity_pub.header(now_ns, "base"),
                                          linear_mps=out.velocity.v_mps, angular_radps=out.velocity.w_rps))  # fmt: skip
    for goal in out.arm_goals:
        x, y, z = goal.wrist_in_chest_m
        log.info("arm goal %s: wrist to (%.3f, %.3f, %.3f) m chest in %.1f s", goal.goal_id, x, y, z, goal.duration_s)
        goal_pub.publish(MotionGoal(header=goal_pub.header(now_ns, "chest"), goal_id=goal.goal_id, limb="right_arm",
                                    style="minimum_jerk", action="give", duration_s=goal.duration_s,
                                    pose=Pose(position=Vector3(x=x, y=y, z=z))))  # fmt: skip
    for action in out.grasps:
        grasp_pub.publish(GraspCommand(header=grasp_pub.header(now_ns, "base"), hand=HAND, action=action))  # type: ignore[arg-type]


def _publish_look(look: LookGoal, goal_id: str, now_ns: int, pubs: list) -> None:  # type: ignore[type-arg]
    x, y, z = look.point_in_chest_m
    log.info("look %s at %s: (%.3f, %.3f, %.3f) m chest", goal_id, look.looking_at, x, y, z)
    for pub, group in zip(pubs, LOOK_GROUPS, strict=True):
        pub.publish(MotionGoal(header=pub.header(now_ns, "chest"), goal_id=goal_id, limb=group, action="look",
                               pose=Pose(position=Vector3(x=x, y=y, z=z))))  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    return service_main("planner", PlannerConfig, run, argv, description=__doc__)


if __name__ == "__main__":
    sys.exit(main())
