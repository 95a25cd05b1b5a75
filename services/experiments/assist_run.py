"""``surrogate experiment drink|raise-arm --runs N --json PATH``: seeded runs of seed 001's two
experiments end to end (:mod:`.assist_stack`), scored from each recording (:mod:`.assist_scores`),
a verdict per target and a report PNG (:mod:`.assist_report`).

A run ends when ``planner/state`` says ``done`` or ``failed`` (its reason is the run's failure), or
after ``--sim-timeout-s`` of sim time (``timeout``). Top-level figures are the worst over the runs
(``min_distance_m`` the least, errors the largest, ``lift_m`` the least); ``per_run`` has each
run's figures, ``failures`` each failed run's seed and reason. Exits non-zero when a verdict fails.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path
from typing import Any

from schemas.planner import PlannerState
from services.experiments.assist_report import plot_report, summary_line
from services.experiments.assist_scores import score_run
from services.experiments.assist_stack import AssistOptions, run_spec, seeds_of
from services.experiments.harness import REPO, RunContext, RunFailed, run_stack
from services.experiments.seeds import parse_seeds

WORST_MAX = ("final_position_error_m", "final_heading_error_deg", "mouth_error_m")
WORST_MIN = ("min_distance_m", "lift_m")


def build_parser(experiment: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=f"surrogate experiment {experiment}", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    default_out = REPO / "recordings" / "experiments" / experiment.replace("-", "_")
    p.add_argument("--runs", type=int, default=1, help="how many seeded runs (seeds --first-seed ...)")
    p.add_argument("--first-seed", type=int, default=0, help="the first run's seed (development seeds: 0-99)")
    p.add_argument("--seeds", default="", help="explicit seeds instead (e.g. 1000-1019: hold-out subjects)")
    p.add_argument("--out", default=str(default_out), help=f"report directory (default {default_out})")
    p.add_argument("--json", help="where to write the figures (default OUT/<experiment>.json)")
    p.add_argument("--decoder", default="fbcca", help="ssvep decoder (fbcca needs no calibration)")
    detectors = "marker,can" if experiment == "drink" else "marker,forearm"
    p.add_argument("--detectors", default=detectors, help=f"vision detectors (default {detectors})")
    p.add_argument("--slam", action="store_true", help="vision runs RGB-D SLAM (default: odometry only)")
    p.add_argument("--late-rate", type=float, default=0.05, help="share of the user's commands fixated late")
    p.add_argument("--wrong-rate", type=float, default=0.05, help="share of the user's commands first fixated wrong")
    p.add_argument("--sim-timeout-s", type=float, default=240.0, help="a run not ended after this sim time fails")
    p.add_argument("--comfort-radius-m", type=float, help="R of Γ round the head (default: the iCub's)")
    p.add_argument("--desired-distance-m", type=float, help="M*'s distance from the body part (default: the iCub's)")
    p.add_argument("--camera-rate-hz", type=float, default=7.5, help="head camera frames per s of sim time")
    p.add_argument("--rescore", help="score this run directory's recordings again instead of running")
    return p


def run_one(seed: int, opts: AssistOptions) -> dict[str, Any]:
    run = seeds_of(seed, opts)
    spec = run_spec(run, opts)
    ended: list[PlannerState] = []
    subs: list[Any] = []

    def done(ctx: RunContext) -> bool:
        if not subs:
            subs.append(ctx.bus.subscribe("planner/state"))
        for item in subs[0].drain():
            state = item.message
            assert isinstance(state, PlannerState)
            if state.state in ("done", "failed") and not ended:
                ended.append(state)
                print(f"  [{spec.name}] planner {state.state} {state.reason} at {ctx.clock.now_s():.1f} s", flush=True)
        return bool(ended) or ctx.clock.now_s() > opts.sim_timeout_s

    def progress(ctx: RunContext) -> str:
        return f"{(len(ended) and ended[0].state) or 'running'}"

    print(f"run seed {seed}: user seat {run.user_seat}, robot start {run.robot_start}, subject {run.subject_seed}",
          flush=True)  # fmt: skip
    started = time.monotonic()
    outcome = run_stack(spec, done, progress)
    figures = score_run(outcome.recording, run, opts)
    figures.update(wall_s=round(time.monotonic() - started, 1), recording=str(outcome.recording))
    return figures


def aggregate(experiment: str, per_run: list[dict[str, Any]]) -> dict[str, Any]:
    report: dict[str, Any] = {
        "experiment": experiment,
        "runs": len(per_run),
        "successes": sum(r["outcome"] == "done" for r in per_run),
        "comfort_radius_m": per_run[0]["comfort_radius_m"] if per_run else None,
        "failures": [
            {"seed": r["seed"], "reason": r["reason"] or r["outcome"]} for r in per_run if r["outcome"] != "done"
        ],
    }
    keys = (
        WORST_MAX + WORST_MIN
        if experiment == "drink"
        else tuple(k for k in WORST_MAX + WORST_MIN if k != "mouth_error_m")
    )
    if experiment == "drink":
        keys = tuple(k for k in keys if k != "lift_m")
    for key in keys:
        values = [r[key] for r in per_run if r.get(key) is not None]
        report[key] = (max(values) if key in WORST_MAX else min(values)) if values else None
    report["distribution"] = {
        key: {"min": min(v), "median": statistics.median(v), "max": max(v), "values": v}
        for key in (*keys, "sim_s", "wall_s")
        if (v := [r[key] for r in per_run if r.get(key) is not None])
    }
    report["wall_s_per_run"] = [r.get("wall_s") for r in per_run]
    report["per_run"] = per_run
    return report


def verdicts(report: dict[str, Any]) -> list[tuple[str, bool, str]]:
    r, n = report, report["runs"]
    radius = r.get("comfort_radius_m") or 0.0
    rows = [
        ("successes >= 19 of 20 (95 %)", n > 0 and r["successes"] >= 0.95 * n, f"{r['successes']}/{n}"),
        ("never inside Γ: min distance >= R - 2 cm", r.get("min_distance_m") is not None and r["min_distance_m"] >= radius - 0.02, f"{r.get('min_distance_m')} m (R {radius} m)"),
        ("final position error <= 2 cm", r.get("final_position_error_m") is not None and r["final_position_error_m"] <= 0.02, f"{r.get('final_position_error_m')} m"),
        ("final heading error <= 2 deg", r.get("final_heading_error_deg") is not None and r["final_heading_error_deg"] <= 2.0, f"{r.get('final_heading_error_deg')} deg"),
    ]  # fmt: skip
    if r["experiment"] == "drink":
        rows.append(
            (
                "can within 2 cm of the mouth target",
                r.get("mouth_error_m") is not None and r["mouth_error_m"] <= 0.02,
                f"{r.get('mouth_error_m')} m",
            )
        )
    else:
        rows.append(
            ("forearm raised >= 10 cm", r.get("lift_m") is not None and r["lift_m"] >= 0.10, f"{r.get('lift_m')} m")
        )
    return rows


def main(experiment: str, argv: list[str] | None = None) -> int:
    args = build_parser(experiment).parse_args(argv)
    out = Path(args.out)
    opts = AssistOptions(experiment, out, decoder=args.decoder, detectors=args.detectors, slam=args.slam,
                         late_rate=args.late_rate, wrong_rate=args.wrong_rate, sim_timeout_s=args.sim_timeout_s,
                         comfort_radius_m=args.comfort_radius_m, desired_distance_m=args.desired_distance_m,
                         camera_rate_hz=args.camera_rate_hz)  # fmt: skip
    try:
        seeds = parse_seeds(args.seeds) if args.seeds else list(range(args.first_seed, args.first_seed + args.runs))
    except ValueError as exc:
        print(f"surrogate experiment {experiment}: {exc}", file=sys.stderr)
        return 2
    per_run = []
    for seed in seeds:
        if args.rescore:
            run = seeds_of(seed, opts)
            recording = (
                Path(args.rescore)
                / f"{experiment.replace('-', '_')}_seed{seed}"
                / f"{experiment.replace('-', '_')}_seed{seed}.mcap"
            )
            per_run.append(score_run(recording, run, opts))
            continue
        try:
            per_run.append(run_one(seed, opts))
        except RunFailed as exc:
            print(f"  seed {seed}: the run failed: {exc}", file=sys.stderr)
            per_run.append({"seed": seed, "outcome": "crashed", "reason": f"stack: {str(exc).splitlines()[0]}",
                            "comfort_radius_m": None, "phases": [], "selections": []})  # fmt: skip
        r = per_run[-1]
        print(
            f"  seed {seed}: {r['outcome']} {r['reason']} (stage {r.get('stage')}, {r.get('sim_s')} s sim, {r.get('wall_s')} s wall)",
            flush=True,
        )
    report = aggregate(experiment, per_run)
    report["verdicts"] = [{"target": t, "pass": ok, "value": v} for t, ok, v in verdicts(report)]
    json_path = Path(args.json) if args.json else out / f"{experiment.replace('-', '_')}.json"
    json_path.parent.mkdir(parents=True, exist_ok=True)
    json_path.write_text(json.dumps(report, indent=1, default=float))
    print(f"wrote {json_path}")
    stem = experiment.replace("-", "_")
    print(f"wrote {plot_report(report, out / f'{stem}_report.png')}")
    print(summary_line(report))
    for target, ok, value in verdicts(report):
        print(f"  {'PASS' if ok else 'FAIL'}  {target}: {value}")
    return 0 if all(ok for _, ok, _ in verdicts(report)) else 1
