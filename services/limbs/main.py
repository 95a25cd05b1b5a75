"""``surrogate limb --limb head``: one limb controller (eyes, head, torso or arm) at 200 Hz of sim time.

Each limb is its own process and lockstep participant (named after the limb: ``eyes``, ``head``,
``torso``, ``arm``). It loads the human motion model (``--model-path``, a file from
``python -m services.motion.fit``; empty: fit one at start-up from ``--trials`` generated
demonstrations per action with ``--seed``, deterministic), builds the iCub's kinematics, and every
tick (``ticks(bus, 0.005, stop, participant=limb)``) reads the newest ``sim/joint_states`` and the
goals on ``motion/goal/{limb}``, steps :class:`~services.limbs.controller.LimbController`, and
publishes ``cmd/joints/{group}`` and ``motion/status/{limb}``. A goal's plan is computed in a
child process while the ticks go on (:mod:`services.limbs.plan_process`), and taken up at a tick
fixed in sim time (``LimbController(background=True)``); the GIL's switch interval is cut to
0.5 ms so that the bus's threads delay a tick by at most that much.
"""

from __future__ import annotations

import logging
import sys
import threading

from pydantic import BaseModel, ConfigDict, Field, field_validator

from schemas.planner import MotionGoal, MotionStatus
from schemas.robot import JointCommand, JointState
from services.bus_api import Bus
from services.limbs.controller import LimbController
from services.limbs.kinematics import RobotKinematics
from services.limbs.plan_process import PlanProcess
from services.limbs.plans import MotionPlanner
from services.motion.actions import ACTION_KINDS
from services.motion.demonstrations.generator import generate_demonstrations
from services.motion.human_model import HumanMotionModel
from services.motion.model_file import load_model
from services.motion.task_conditioned import TaskConditionedModel
from services.runtime import service_main
from services.ticks import ticks

log = logging.getLogger("surrogate.limb")

GIL_SWITCH_INTERVAL_S = 0.0005
"""How long another thread (the bus's deliveries) may hold the GIL while the tick waits for it [s] (Python's default: 5 ms)."""

GROUP_OF_LIMB = {"eyes": "eyes", "head": "head", "torso": "torso", "arm": "right_arm"}
"""Service (and lockstep participant) name → the limb group it commands and reports on."""


class LimbConfig(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    limb: str = Field(default="head", description=f"which limb: one of {list(GROUP_OF_LIMB)}")
    model_path: str = Field(default="", description="human motion model file (.npz); empty: fit one at start-up")
    trials: int = Field(default=10, ge=2, le=200, description="generated demonstrations per action when fitting")
    seed: int = Field(default=0, ge=0, description="seed of the generated demonstrations when fitting")
    period_s: float = Field(default=0.005, gt=0, description="loop period [s of sim time]")
    delay_s: float = Field(default=0.005, ge=0, le=0.05, description="command-to-servo delay compensated [s]")
    state_timeout_s: float = Field(default=0.05, gt=0, description="joint states older than this: hold [s]")
    conditioned: bool = Field(
        default=False,
        description="also fit the task-conditioned models (goals at any seat bearing) on --trials generated demonstrations",
    )

    @field_validator("limb")
    @classmethod
    def _known_limb(cls, value: str) -> str:
        if value not in GROUP_OF_LIMB:
            raise ValueError(f"limb {value!r}: choose one of {list(GROUP_OF_LIMB)}")
        return value


def human_model(cfg: LimbConfig) -> HumanMotionModel:
    """The model file if given, else a model fitted on generated demonstrations (deterministic)."""
    if cfg.model_path:
        return load_model(cfg.model_path)
    return HumanMotionModel().fit(generate_demonstrations(cfg.trials, seed=cfg.seed))


def controller_for(cfg: LimbConfig, model: HumanMotionModel | None = None) -> LimbController:
    """The limb's controller; its planning process is spawned first, so the process's imports
    overlap the fitting here (call :meth:`LimbController.wait_ready` before the first tick)."""
    plan_process = PlanProcess()
    conditioned: dict[str, TaskConditionedModel] = {}
    if cfg.conditioned:
        demos = generate_demonstrations(cfg.trials, seed=cfg.seed)
        conditioned = {str(kind): TaskConditionedModel(kind).fit(demos) for kind in ACTION_KINDS}
    planner = MotionPlanner(model or human_model(cfg), RobotKinematics(), cfg.period_s, conditioned)
    return LimbController(
        GROUP_OF_LIMB[cfg.limb], planner, cfg.period_s, cfg.delay_s, cfg.state_timeout_s, background=True,
        plan_process=plan_process,
    )  # fmt: skip


def run(bus: Bus, cfg: LimbConfig, stop: threading.Event, controller: LimbController | None = None) -> None:
    group = GROUP_OF_LIMB[cfg.limb]
    sys.setswitchinterval(GIL_SWITCH_INTERVAL_S)
    states = bus.subscribe("sim/joint_states")
    goals = bus.subscribe("motion/goal/{limb}", group)
    command_pub = bus.publisher("cmd/joints/{group}", group)
    status_pub = bus.publisher("motion/status/{limb}", group)
    # up before the (slow) model and planner: a lockstep master waits for the first tick instead
    bus.ready()
    ctrl = controller or controller_for(cfg)
    ctrl.wait_ready()
    names = list(ctrl.joints)
    log.info("%s controller ready (joints %s)", cfg.limb, ", ".join(names))
    try:
        for tick in ticks(bus, cfg.period_s, stop, participant=cfg.limb):
            updates = []
            for item in goals.drain():
                goal = item.message
                assert isinstance(goal, MotionGoal)
                updates += ctrl.on_goal(goal, tick.stamp_ns)
            newest = states.latest()
            state = newest.message if newest is not None else None
            assert state is None or isinstance(state, JointState)
            measured = state.as_dict() if state is not None else None
            velocity = (
                dict(zip(state.name, state.velocity, strict=True)) if state is not None and state.velocity else None
            )
            stamp = state.header.stamp_ns if state is not None else None
            command, more = ctrl.step(tick.stamp_ns, measured, stamp, velocity)
            for update in updates + more:
                log.info("%s goal %r: %s %s", cfg.limb, update.goal_id, update.state, update.detail)
                status_pub.publish(
                    MotionStatus(
                        header=status_pub.header(tick.stamp_ns),
                        goal_id=update.goal_id,
                        limb=group,  # type: ignore[arg-type]
                        state=update.state,  # type: ignore[arg-type]
                        progress=update.progress,
                        detail=update.detail,
                    )
                )
            if command is not None:
                header = command_pub.header(stamp if stamp is not None else tick.stamp_ns)
                command_pub.publish(JointCommand(header=header, group=group, name=names, position=command.tolist()))  # type: ignore[arg-type]
    finally:
        ctrl.close()
        states.close()
        goals.close()


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    limb = next((args[i + 1] for i, a in enumerate(args[:-1]) if a == "--limb"), "head")
    return service_main(limb, LimbConfig, run, args, description=__doc__)


if __name__ == "__main__":
    sys.exit(main())
