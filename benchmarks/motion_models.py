"""Cost of the human motion models (seed 000) on one core: fitting, and what a 200 Hz limb loop
would call per goal and per tick.

- ``fit_s``: :class:`HumanMotionModel` on ``--trials`` generated demonstrations per action;
- ``trajectory_ms``: the whole mean trajectory of one action at 200 Hz (once per goal);
- ``step_us``: one time sample of wrist, head and torso from the GMRs (per tick, if not precomputed);
- ``neck_torso_joints_us``: head and torso quaternions to the iCub's joint angles for one tick;
- ``observer_ms``: the observer naming the action from 40 % of a movement.

Run::

    python benchmarks/motion_models.py [--trials 10] [--repeats 200] [--json PATH]

Prints medians (the machine is shared) and writes them as JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")  # one core, before numpy loads BLAS
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

from services.motion.actions import Action
from services.motion.demonstrations.generator import generate_demonstrations
from services.motion.human_model import HumanMotionModel
from services.motion.icub_joint_map import neck_joints, torso_joints
from services.motion.observer import ActionObserver, Observation

DEFAULT_JSON = Path(__file__).resolve().parent / "results" / "motion_models.json"


def median_s(fn, repeats: int) -> float:  # type: ignore[no-untyped-def]
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--trials", type=int, default=10, help="generated trials per action (default 10)")
    parser.add_argument("--repeats", type=int, default=200)
    parser.add_argument("--json", type=Path, default=None, help=f"write results here (e.g. {DEFAULT_JSON})")
    args = parser.parse_args(argv)
    demos = generate_demonstrations(args.trials, seed=0)
    t0 = time.perf_counter()
    model = HumanMotionModel().fit(demos)
    fit_s = time.perf_counter() - t0
    action = Action("give", "left")
    parts = model.action_model(action)
    t = np.array([0.6])
    results = {
        "trials_per_action": args.trials,
        "fit_s": fit_s,
        "trajectory_ms": 1e3 * median_s(lambda: model.trajectory(action, 200.0), max(10, args.repeats // 10)),
        "step_us": 1e6
        * median_s(lambda: (parts.wrist.predict(t), parts.head.predict(t), parts.torso.predict(t)), args.repeats),
    }
    trajectory = model.trajectory(action)
    head, torso = trajectory.head_xyzw[:1], trajectory.torso_xyzw[:1]
    results["neck_torso_joints_us"] = 1e6 * median_s(lambda: (neck_joints(head), torso_joints(torso)), args.repeats)
    observer = ActionObserver().fit(demos)
    probe = Observation.from_demonstration(generate_demonstrations(1, seed=1, actions=(action,))[0])
    until = 0.4 * float(probe.time_s[-1])
    results["observer_ms"] = 1e3 * median_s(lambda: observer.predict(probe, until), max(10, args.repeats // 10))
    print(f"{'measure':24s} value")
    for key, value in results.items():
        print(f"{key:24s} {value:.3f}" if isinstance(value, float) else f"{key:24s} {value}")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
