"""The four limb controllers beside the simulator at real time: loop timing, IK cost, IK tracking.

On the wire (experiment harness, not in lockstep): ``surrogate sim --rtf 1 --no-camera`` on the
planar base at ``ACTOR_STANCE`` and ``surrogate limb --limb eyes|head|torso|arm`` (one model file),
with a human-like goal every 3.5 s of sim time (the six actions in turn) sent by this process.
From the recording:

Goals and counting start once all four limbs have sent a command (they declare themselves up
before their planners are ready); ticks count from a second after that.

- ``deadline_miss_rate``: the fraction of the sim's 200 Hz ticks (``sim/clock``) for which a limb
  sent no command answering that tick's joint states (all four limbs pooled); ``planning_misses``
  counts those within 1 s after a goal arrived (while its plan is computed in the limb's planning
  process),
  ``misses_answered_with_the_previous_state`` those where a command went out on the tick but
  answered the joint states of the tick before;
- ``period_jitter_us_p99``: p99 of ``|gap − 5 ms|`` between consecutive commands of one limb as
  the recorder received them (wall clock) [µs];

In this process, on the same plans:

- ``ik_ms_p99``: CPU time (this thread's, ``time.thread_time``) of one damped-least-squares step
  of the arm per path sample [ms] (warm-started from the previous sample's solution and limited
  to ``iterations_per_sample`` iterations, plus ``retry_iterations`` where the error is still
  above ``retry_above_m``, ``WristIk.sample_step`` as the planner's ``track`` does it), over the six
  actions' mapped human wrist paths; ``ik_wall_ms_p99`` the same in wall time, which on the
  shared machine includes the time the process was not scheduled (0.1 ms steps taking 10-20 ms
  every 20 or so samples);
- ``ik_tracking_error_mm``: per action, the largest distance of the planned wrist from the mapped
  human path [mm] (the arm's 7 joints, the torso as the human model moves it).

    python benchmarks/limb_loop.py [--seconds 25] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from schemas.planner import MotionGoal
from schemas.robot import Clock, JointCommand
from services.experiments.harness import RunContext, RunSpec, read_recording, run_stack, service
from services.limbs.kinematics import RobotKinematics
from services.limbs.main import GROUP_OF_LIMB
from services.limbs.plans import MotionPlanner
from services.motion.actions import ALL_ACTIONS
from services.motion.demonstrations.generator import generate_demonstrations
from services.motion.human_model import HumanMotionModel
from services.motion.model_file import save_model
from services.motion.workspace_map import WorkspaceMap
from sim import layout as L
from sim.joints import HOME_POSTURE, LIMB_JOINTS

LIMBS = tuple(GROUP_OF_LIMB)


def ik_figures(model: HumanMotionModel) -> dict[str, object]:
    planner = MotionPlanner(model, RobotKinematics())
    times, walls, tracking = [], [], {}
    arm, torso = LIMB_JOINTS["right_arm"], LIMB_JOINTS["torso"]
    for action in ALL_ACTIONS:
        human = model.trajectory(action, 200.0)
        path = WorkspaceMap().human_to_robot(human.wrist_m)
        plan = planner.plan(action, "human_like")
        tracking[action.key] = round(1e3 * float(plan.ik_error_m.max()), 2)
        ik = planner.arm_ik
        adr = planner.kinematics.qpos_address(torso)
        planner.kinematics.data.qpos[adr] = plan.joints_rad["torso"][0]
        q = rest = ik.solve(path[0], np.array([HOME_POSTURE.get(j, 0.0) for j in arm])).q_rad  # the start, once
        retry = True
        for i, point in enumerate(path[1:], start=1):
            planner.kinematics.data.qpos[adr] = plan.joints_rad["torso"][i]
            started, cpu = time.perf_counter(), time.thread_time()
            result, retry = ik.sample_step(point, q, rest, retry)  # as track() does it
            q = result.q_rad
            times.append(1e3 * (time.thread_time() - cpu))
            walls.append(1e3 * (time.perf_counter() - started))
    planner.kinematics.reset()
    return {
        "ik_ms_p50": round(float(np.percentile(times, 50)), 4),
        "ik_ms_p99": round(float(np.percentile(times, 99)), 4),
        "ik_wall_ms_p50": round(float(np.percentile(walls, 50)), 4),
        "ik_wall_ms_p99": round(float(np.percentile(walls, 99)), 4),
        "ik_iterations_per_sample": planner.arm_ik.iterations_per_sample,
        "ik_tracking_error_mm": tracking,
    }


def loop_figures(model_path: Path, seconds: float, out_dir: Path) -> dict[str, object]:
    s = L.ACTOR_STANCE
    sim = service("surrogate", "sim", "--rtf", "1", "--no-camera", "--base-mode", "planar", "--robot-x", str(s.x),
                  "--robot-y", str(s.y), depends_on=("router", "recorder", *LIMBS))  # fmt: skip
    limbs = {n: service("surrogate", "limb", "--limb", n, "--model-path", str(model_path)) for n in LIMBS}
    spec = RunSpec(name="limb_loop", services={**limbs, "sim": sim}, out_dir=out_dir, lockstep=False)
    spec.wall_timeout_s = 120 + 3 * seconds
    sent: list[float] = []
    commanding: set[str] = set()
    subscriptions: list[Any] = []
    origin: list[float] = []  # sim time [s] at which all four limbs had sent a command

    def done(ctx: RunContext) -> bool:
        now = ctx.clock.now_s()
        if not origin:  # the limbs say they are up before their planners are: wait for their ticks
            if not subscriptions:
                subscriptions.append(ctx.bus.subscribe("cmd/joints/{group}"))
            commanding.update(str(item.message.group) for item in subscriptions[0].drain())
            if commanding >= set(GROUP_OF_LIMB.values()):
                origin.append(now)
                subscriptions[0].close()
            return False
        k = len(sent)
        start = origin[0] + 2.0 + 3.5 * k
        if now >= start - 1.0 and start + 2.0 < origin[0] + seconds:
            action = ALL_ACTIONS[k % len(ALL_ACTIONS)]
            for group in GROUP_OF_LIMB.values():
                pub = ctx.bus.publisher("motion/goal/{limb}", group)
                pub.publish(MotionGoal(header=pub.header(round(now * 1e9)), goal_id=f"g{k}", limb=group,  # type: ignore[arg-type]
                                       action=action.kind, side=action.side, style="human_like",
                                       start_time_ns=round(start * 1e9)))  # fmt: skip
            sent.append(start)
        return now >= origin[0] + seconds

    outcome = run_stack(spec, done)
    clock_stamps: list[int] = []
    answered: dict[str, set[int]] = {g: set() for g in GROUP_OF_LIMB.values()}
    arrivals: dict[str, list[tuple[int, int]]] = {g: [] for g in GROUP_OF_LIMB.values()}
    for r in read_recording(outcome.recording, types=(Clock, JointCommand)):
        if isinstance(r.message, Clock):
            clock_stamps.append(r.message.header.stamp_ns)
        elif isinstance(r.message, JointCommand):
            answered[r.message.group].add(r.message.header.stamp_ns)
            arrivals[r.message.group].append((r.message.header.stamp_ns, r.log_time_ns))
    first = (origin[0] + 1.0) * 1e9  # a second after every limb commanded, before the end
    ticks = [t for t in clock_stamps if first <= t <= clock_stamps[-1] - 1e8]
    goal_windows = [(start - 1.0, start) for start in sent]
    misses = planning = stale = 0
    for stamps in answered.values():
        for t in ticks:
            if t not in stamps:
                misses += 1
                planning += any(a <= t * 1e-9 <= b for a, b in goal_windows)
                stale += (t - 5_000_000) in stamps
    # a tick answered with the previous tick's state (the clock overtook the joint states) counts as a miss
    logged = [np.sort([log for stamp, log in a if stamp >= first]) for a in arrivals.values()]
    gaps = np.concatenate([np.abs(np.diff(a) - 5_000_000) / 1e3 for a in logged if len(a) > 2])
    return {
        "ticks": len(ticks) * len(answered),
        "deadline_misses": misses,
        "planning_misses": planning,
        "misses_answered_with_the_previous_state": stale,
        "deadline_miss_rate": misses / max(1, len(ticks) * len(answered)),
        "period_jitter_us_p50": round(float(np.percentile(gaps, 50)), 1),
        "period_jitter_us_p99": round(float(np.percentile(gaps, 99)), 1),
        "sim_s": round(outcome.sim_s, 2),
        "wall_s": round(outcome.wall_s, 1),
        "goals": len(sent),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=25.0, help="sim seconds of the real-time run")
    parser.add_argument("--trials", type=int, default=10)
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--keep", type=Path, default=None, help="keep the run's recording and logs in this directory")
    args = parser.parse_args(argv)
    model = HumanMotionModel().fit(generate_demonstrations(args.trials, seed=0))
    with tempfile.TemporaryDirectory() as tmp:
        model_path = save_model(Path(tmp) / "human_motion.npz", model)
        results = {**ik_figures(model), **loop_figures(model_path, args.seconds, args.keep or Path(tmp))}
    print(f"{'figure':28s} value")
    for key, value in results.items():
        print(f"{key:28s} {value}")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
