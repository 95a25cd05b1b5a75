"""Test helper: the four limb controllers closed around the simulator in one process, no bus.

Each tick (5 ms) the controllers read the sim's joint states of that instant and their commands
act from the next physics step on, as in lockstep. Returns what the joints did, for tests and
benchmarks that check the controllers against their plans without starting processes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from schemas.base import Header
from schemas.planner import MotionGoal
from services.limbs.controller import LIMBS, LimbController
from services.limbs.plans import MotionPlanner
from services.limbs.status import StatusUpdate
from services.sim.physics import Simulation
from sim import layout as L
from sim.joints import ALL_JOINTS, LIMB_JOINTS
from sim.scene import SceneConfig

PERIOD_NS = 5_000_000


@dataclass
class LoopRecord:
    time_ns: np.ndarray
    """(n,) tick stamps [ns]."""
    positions: dict[str, np.ndarray]
    """Joint name → (n,) measured angle [rad] at each tick."""
    statuses: list[tuple[str, StatusUpdate]]


def run_goal(planner: MotionPlanner, action: str, side: str, style: str, lead_in_s: float = 0.5,
             after_s: float = 0.2, seed: int = 0, delay_s: float = 0.005, lag_compensation: bool = True) -> LoopRecord:  # fmt: skip
    sim = Simulation(SceneConfig.at(L.ACTOR_STANCE, base_mode="planar"))
    steps = round(PERIOD_NS * 1e-9 / sim.timestep_s)
    controllers = {limb: LimbController(limb, planner, delay_s=delay_s) for limb in LIMBS}
    if not lag_compensation:
        for ctrl in controllers.values():
            ctrl.time_constants_s = ctrl.time_constants_s * 0.0
    start_ns = round(lead_in_s * 1e9 / PERIOD_NS) * PERIOD_NS
    statuses: list[tuple[str, StatusUpdate]] = []
    times, rows = [], []
    now = 0
    goal_sent = False
    end_ns = None
    while end_ns is None or now <= end_ns:
        readout = sim.joints()
        measured = dict(zip(ALL_JOINTS, readout.position.tolist(), strict=True))
        velocity = dict(zip(ALL_JOINTS, readout.velocity.tolist(), strict=True))
        times.append(now)
        rows.append(readout.position.copy())
        targets: dict[str, float] = {}
        for limb, ctrl in controllers.items():
            if not goal_sent:
                goal = MotionGoal(header=Header(stamp_ns=now), goal_id="g", limb=limb, style=style,  # type: ignore[arg-type]
                                  action=action, side=side, start_time_ns=start_ns, seed=seed)  # type: ignore[arg-type]  # fmt: skip
                statuses += [(limb, u) for u in ctrl.on_goal(goal, now)]
            command, updates = ctrl.step(now, measured, now, velocity)
            statuses += [(limb, u) for u in updates]
            if command is not None:
                targets.update(zip(LIMB_JOINTS[limb], command.tolist(), strict=True))  # type: ignore[index]
        if not goal_sent:
            goal_sent = True
            plan = planner.plan(controllers["head"].active.goal.action, style, seed)  # type: ignore[union-attr]
            end_ns = start_ns + round(plan.duration_s * 1e9) + round(after_s * 1e9)
        sim.set_joint_targets(targets)
        sim.step(steps)
        now += PERIOD_NS
    positions = {name: np.array([r[i] for r in rows]) for i, name in enumerate(ALL_JOINTS)}
    return LoopRecord(np.array(times), positions, statuses)
