"""``surrogate experiment placing-giving``: the six actions of seed 000 with both controllers, in the
running stack, in lockstep, recorded, then Table I and its companions scored from the recording.

The stack (experiment harness): ``surrogate sim --lockstep --lockstep-wait-for eyes,head,torso,arm
--rtf 0 --no-camera`` with the robot on the planar base at ``ACTOR_STANCE``, and the four limb
controllers (``surrogate limb --limb X``), which all load one human-model file fitted here first
(``--trials`` generated demonstrations per action, ``--seed``). This process sends the goals
(``motion/goal/{limb}``, one goal id, style and common start time for all four limbs), each
``--lead-s`` of sim time before its start, one movement every ``--spacing-s``. It waits for every
limb to report each goal's end, then scores the recording
(:mod:`services.experiments.placing_giving_scores`), writes the figures
(:mod:`services.experiments.placing_giving_figures`), the JSON and a verdict per target; it exits
non-zero when a part crashed, a goal did not complete, or a verdict failed.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from schemas.planner import MotionGoal, MotionStatus
from schemas.robot import JointState
from services.experiments.harness import RunContext, RunFailed, RunSpec, read_recording, run_stack, service
from services.experiments.placing_giving_generalisation import SEATS, goal_id
from services.experiments.placing_giving_generalisation import score as score_generalisation
from services.experiments.placing_giving_scores import (
    RATE_HZ,
    STYLE_KEYS,
    Movement,
    aggregate,
    legibility,
    observation_of,
    score_movement,
    verdicts,
    wrist_path,
)
from services.limbs.kinematics import RobotKinematics
from services.limbs.main import GROUP_OF_LIMB
from services.limbs.plans import MotionPlanner
from services.limbs.take_up import PLAN_ALLOWANCE_S, TAKE_UP_LEAD_S
from services.motion.actions import ACTION_KINDS, ALL_ACTIONS, Action
from services.motion.demonstrations.generator import generate_demonstrations
from services.motion.human_model import HumanMotionModel
from services.motion.model_file import load_model, save_model
from services.motion.observer import ActionObserver
from services.motion.task_conditioned import TaskConditionedModel
from sim import layout as L

REPO = Path(__file__).resolve().parents[2]
DEFAULT_DIR = REPO / "recordings" / "experiments" / "placing_giving"
LIMB_SERVICES = tuple(GROUP_OF_LIMB)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="surrogate experiment placing-giving", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    p.add_argument("--out", default=str(DEFAULT_DIR), help=f"report directory (default {DEFAULT_DIR})")
    p.add_argument("--json", help="where to write the figures (default OUT/placing_giving.json)")
    p.add_argument("--trials", type=int, default=10, help="generated demonstrations per action for the model")
    p.add_argument("--seed", type=int, default=0, help="seed of the demonstrations (and of the goals' fixations)")
    p.add_argument("--actions", default=",".join(a.key for a in ALL_ACTIONS), help="comma-separated action keys")
    p.add_argument("--styles", default="human_like,minimum_jerk", help="comma-separated styles")
    p.add_argument("--spacing-s", type=float, default=3.5, help="sim time between movement starts [s]")
    p.add_argument(
        "--lead-s",
        type=float,
        default=2.0,
        help="goals are sent this long before their start [s] (at least 1.25 s: the limbs take a goal up 1 s before its start when it arrives 0.25 s before that)",
    )
    p.add_argument("--rescore", help="score this recording (and OUT's model file) instead of running")
    p.add_argument("--no-plots", action="store_true")
    p.add_argument(
        "--no-generalisation", action="store_true", help="skip the goals at seats between the demonstrated ones"
    )
    return p


Scheduled = tuple[str, Action, str, float, float | None]
"""(goal id, action, style, start [s of sim time], seat bearing [rad] or None)."""


def schedule(
    actions: list[Action], styles: list[str], spacing_s: float, generalisation: bool = False
) -> list[Scheduled]:
    """Every action by every style, in order, then (``generalisation``) the human-like goals at the
    seats between the demonstrated ones."""
    out: list[Scheduled] = []
    for k, (style, action) in enumerate((s, a) for s in styles for a in actions):
        out.append((f"{STYLE_KEYS[style]}-{action.key}", action, style, 2.0 + k * spacing_s, None))
    for action, bearing, _ in SEATS if generalisation else ():
        out.append((goal_id(action, bearing), action, "human_like", 2.0 + len(out) * spacing_s, bearing))
    return out


def stack_spec(model_path: Path, out_dir: Path, conditioned: tuple[str, ...] = ()) -> RunSpec:
    s = L.ACTOR_STANCE
    sim = service("surrogate", "sim", "--lockstep", "--lockstep-wait-for", ",".join(LIMB_SERVICES), "--rtf", "0",
                  "--no-camera", "--base-mode", "planar", "--robot-x", str(s.x), "--robot-y", str(s.y),
                  "--robot-yaw", str(s.yaw), depends_on=("router", "recorder", *LIMB_SERVICES))  # fmt: skip
    services = {
        name: service("surrogate", "limb", "--limb", name, "--model-path", str(model_path), *conditioned)
        for name in LIMB_SERVICES
    }
    return RunSpec(name="placing_giving", services={**services, "sim": sim}, out_dir=out_dir)


def run(args: argparse.Namespace, model_path: Path, plan: list[Scheduled]) -> Path:
    from services.bus_api import Publisher

    conditioned = ("--conditioned", "--trials", str(args.trials), "--seed", str(args.seed))
    spec = stack_spec(model_path, Path(args.out), conditioned if any(p[4] is not None for p in plan) else ())
    end_s = plan[-1][3] + args.spacing_s
    spec.wall_timeout_s = 120.0 + 60.0 * end_s
    sent: set[str] = set()
    finished: dict[str, set[str]] = {}
    publishers: dict[str, Publisher[Any]] = {}
    status_subs: list[Any] = []

    def done(ctx: RunContext) -> bool:
        if not publishers:
            for name, group in GROUP_OF_LIMB.items():
                publishers[name] = ctx.bus.publisher("motion/goal/{limb}", group)
            status_subs.append(ctx.bus.subscribe("motion/status/{limb}"))
        for item in status_subs[0].drain():
            m = item.message
            if isinstance(m, MotionStatus) and m.state in ("succeeded", "failed", "cancelled", "refused"):
                finished.setdefault(m.goal_id, set()).add(f"{m.limb}:{m.state}")
        now = ctx.clock.now_s()
        for gid, action, style, start, bearing in plan:
            if gid in sent or now < start - args.lead_s:
                continue
            if now > start - 0.1:
                raise RunFailed(f"sim time {now:.2f} s ran past goal {gid}'s send time (start {start:.2f} s)")
            if now > start - TAKE_UP_LEAD_S - PLAN_ALLOWANCE_S:
                print(f"  warning: goal {gid} sent at {now:.2f} s, too late for its take-up at "
                      f"{start - TAKE_UP_LEAD_S:.2f} s: this run is not reproducible", flush=True)  # fmt: skip
            for name, group in GROUP_OF_LIMB.items():
                pub = publishers[name]
                pub.publish(MotionGoal(header=pub.header(round(now * 1e9), "chest"), goal_id=gid, limb=group,  # type: ignore[arg-type]
                                       style=style, action=action.kind, side=action.side,  # type: ignore[arg-type]
                                       start_time_ns=round(start * 1e9), seed=args.seed, seat_bearing_rad=bearing))  # fmt: skip
            sent.add(gid)
            print(f"  goal {gid}: {action.key} {style} starts at {start:.2f} s", flush=True)
        return len(sent) == len(plan) and all(len(finished.get(g, ())) == len(GROUP_OF_LIMB) for g, *_ in plan)

    def progress(ctx: RunContext) -> str:
        return f"{len(sent)}/{len(plan)} goals sent, {sum(len(v) == 4 for v in finished.values())} finished"

    outcome = run_stack(spec, done, progress)
    print(f"ran {outcome.sim_s:.1f} s of sim time in {outcome.wall_s:.0f} s; recorded {outcome.recording}")
    return outcome.recording


def movements(recording: Path, planner: MotionPlanner) -> tuple[list[Movement], dict[str, list[str]]]:
    """Each goal's movement from the recording, and each goal's final statuses."""
    goals: dict[str, MotionGoal] = {}
    ends: dict[str, list[str]] = {}
    stamps, rows, names = [], [], None
    for r in read_recording(recording, types=(JointState, MotionGoal, MotionStatus)):
        m = r.message
        if isinstance(m, JointState):
            names = names or m.name
            stamps.append(m.header.stamp_ns)
            rows.append(m.position)
        elif isinstance(m, MotionGoal) and m.limb == "head":
            goals[m.goal_id] = m
        elif isinstance(m, MotionStatus) and m.state in ("succeeded", "failed", "cancelled", "refused"):
            ends.setdefault(m.goal_id, []).append(f"{m.limb}: {m.state} {m.detail}".strip())
    if names is None:
        raise RunFailed(f"{recording}: no sim/joint_states recorded")
    t, q = np.array(stamps), np.array(rows)
    out = []
    for gid, g in goals.items():
        action = Action(g.action, g.side)  # type: ignore[arg-type]
        assert g.start_time_ns is not None
        if g.seat_bearing_rad is None:
            n = len(planner.human_model.trajectory(action, RATE_HZ).time_s)
            fixations = planner.fixations(action, g.seed)
        else:
            n = planner.plan(action, g.style, g.seed, None, "head", g.seat_bearing_rad).n_samples
            fixations = planner.fixations(action, g.seed, (n - 1) / RATE_HZ)
        first = int(np.searchsorted(t, g.start_time_ns))
        window = slice(first, first + n)
        times = np.arange(n) / RATE_HZ
        gaze = tuple(
            next((f.target for f in fixations if f.start_s <= s < f.end_s), fixations[-1].target) for s in times
        )
        joints = {name: q[window, i] for i, name in enumerate(names)}
        out.append(Movement(gid, action, g.style, g.start_time_ns, joints, gaze, g.seat_bearing_rad))
    return out, ends


def score(recording: Path, model: HumanMotionModel, args: argparse.Namespace) -> dict[str, Any]:
    kinematics = RobotKinematics()
    demos = generate_demonstrations(args.trials, seed=args.seed)
    conditioned = {str(kind): TaskConditionedModel(kind).fit(demos) for kind in ACTION_KINDS}
    planner = MotionPlanner(model, kinematics, conditioned=conditioned)
    moves, ends = movements(recording, planner)
    scores: dict[tuple[str, str], dict[str, Any]] = {}
    observations: dict[str, list[Any]] = {}
    observer = ActionObserver().fit(generate_demonstrations(8, seed=args.seed + 100))
    for mv in moves:
        if mv.seat_bearing_rad is not None:
            continue
        s = score_movement(model, kinematics, mv)
        scores[(mv.action.key, mv.style)] = s
        observations.setdefault(STYLE_KEYS[mv.style], []).append(
            (mv.action, observation_of(mv, wrist_path(kinematics, mv)))
        )
        print(f"  scored {mv.goal_id}: head J err {s['head']['relative_jerk_error']:.3f}, torso {s['torso']['relative_jerk_error']:.3f}, "
              f"rms head {s['head']['rms_angle_error_deg']:.2f} deg, torso {s['torso']['rms_angle_error_deg']:.2f} deg, "
              f"path {s['wrist_path_error']:.3f}, final {100 * s['final_wrist_error_m']:.1f} cm", flush=True)  # fmt: skip
    report = aggregate(scores)
    legible = {key: legibility(observer, obs) for key, obs in observations.items()}
    report["legibility"] = {key: v["accuracy_at_40pct"] for key, v in legible.items()}
    report["legibility_detail"] = legible
    report["generalisation"] = score_generalisation(moves, kinematics)
    report["goal_ends"] = ends
    report["incomplete"] = sorted(g for g, e in ends.items() if any("succeeded" not in x for x in e) or len(e) < 4)
    report["recording"] = str(recording)
    report["verdicts"] = verdicts(report)
    if not args.no_plots:
        from services.experiments.placing_giving_figures import plot_all

        report["figures"] = [str(p) for p in plot_all(model, scores, Path(args.out))]
    return report  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    model_path = out / "human_motion.npz"
    try:
        actions = [Action.from_key(k) for k in args.actions.split(",") if k]
        styles = [s for s in args.styles.split(",") if s]
        unknown = [s for s in styles if s not in STYLE_KEYS]
        if unknown or not actions or not styles:
            raise ValueError(f"styles {unknown} are not among {list(STYLE_KEYS)}, or no action/style given")
    except ValueError as exc:
        print(f"surrogate experiment placing-giving: {exc}", file=sys.stderr)
        return 2
    if args.rescore:
        model, recording = load_model(model_path), Path(args.rescore)
    else:
        print(f"fitting the human model on {args.trials} generated demonstrations per action (seed {args.seed}) ...")
        model = HumanMotionModel().fit(generate_demonstrations(args.trials, seed=args.seed))
        save_model(model_path, model)
        try:
            recording = run(args, model_path, schedule(actions, styles, args.spacing_s, not args.no_generalisation))
        except RunFailed as exc:
            print(f"surrogate experiment placing-giving: the run failed: {exc}", file=sys.stderr)
            return 1
    report = score(recording, model, args)
    json_path = Path(args.json) if args.json else out / "placing_giving.json"
    json_path.parent.mkdir(parents=True, exist_ok=True)
    json_path.write_text(json.dumps(report, indent=1, default=float))
    print(f"wrote {json_path}")
    for row in report["verdicts"]:
        print(
            f"  {'PASS' if row['pass'] else 'FAIL'}  {row['target']}: {row['value']:.4g} (target {row['op']} {row['limit']})"
        )
    if report["incomplete"]:
        print(f"goals that did not complete on every limb: {report['incomplete']}", file=sys.stderr)
    return 0 if all(r["pass"] for r in report["verdicts"]) and not report["incomplete"] else 1


if __name__ == "__main__":
    sys.exit(main())
