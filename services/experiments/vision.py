"""``surrogate experiment vision``: the vision figures of issue 11 against the sim's ground truth,
with the camera's noise model on.

- ``marker.*`` and ``false_detections``: the marker pipeline on seeded views of the HMD marker at
  0.8-1.3 m and on seeded views of the room without it (:mod:`services.vision.marker_evaluation`,
  rendered without the bus; every detector of ``surrogate vision`` is the marker one today);
- ``slam.*`` and ``memory.*``: the closed loop (:mod:`.vision_closed_loop`): sim, camera, vision
  and the path driver in lockstep on the harness, recorded, scored from the recording;
- ``slam_corrupted_odometry.*``: SLAM again on that recording's frames with the odometry made
  3 % long and drifting 0.02 rad/m (:mod:`.vision_odometry_rerun`; the sim's odometry is exact);
- ``can.*`` and ``forearm.*``: the textured can (look-alike cans beside it) and the forearm on
  seeded noisy views (:mod:`.vision_learned`); their false detections count in
  ``false_detections`` with the marker's.

Writes ``vision.json`` (or ``--json``), ``vision_marker_errors.png`` and ``vision_slam.png``;
exits 1 naming a part that crashed or a figure that missed its target.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[2]
DEFAULT_DIR = REPO / "recordings" / "experiments" / "vision"
TARGETS = {
    ("marker", "median_mm"): 5.0,
    ("marker", "p95_mm"): 5.0,
    ("marker", "median_deg"): 1.0,
    ("marker", "p95_deg"): 1.0,
    ("slam", "drift_pct"): 1.0,
    ("memory", "error_mm"): 30.0,
    ("can", "median_mm"): 10.0,
    ("can", "p95_mm"): 10.0,
    ("forearm", "median_mm"): 20.0,
    ("forearm", "p95_mm"): 20.0,
}
"""Upper bounds from the issue (HMD marker 5 mm and 1°, the can 1 cm, the forearm 2 cm, drift 1 %
of the distance, memory 3 cm); the can's recall must also reach :data:`CAN_RECALL`."""
CAN_RECALL = 0.95


def add_parser(sub: Any) -> None:
    from services.experiments.vision_learned import add_arguments as add_learned_arguments

    p = sub.add_parser("vision", help="markers, SLAM drift, the object memory, false detections vs ground truth")
    p.add_argument("--json", help="where to write the figures (default OUT/vision.json)")
    p.add_argument("--out", default=str(DEFAULT_DIR), help=f"report directory (default {DEFAULT_DIR})")
    p.add_argument("--seed", type=int, default=0, help="seeds the marker views and the camera noise")
    p.add_argument("--marker-views", type=int, default=200, help="seeded views of the HMD marker")
    p.add_argument("--empty-views", type=int, default=100, help="seeded views without any object")
    p.add_argument("--no-closed-loop", action="store_true", help="skip the SLAM and memory run")
    p.add_argument("--speed-mps", type=float, default=0.1, help="walking speed [m/s] (the paper's v*, the sim's limit)")
    p.add_argument("--turn-radps", type=float, default=0.15, help="turn rate [rad/s] (the paper's ω*, the sim's limit)")
    p.add_argument("--rtf", type=float, default=0.0, help="the most sim s per wall s (0: as fast as lockstep goes)")
    p.add_argument("--wall-timeout-s", type=float, default=1800.0)
    p.add_argument("--rescore", help="score this recording of the closed loop instead of running one")
    p.add_argument("--no-rerun", action="store_true", help="skip SLAM re-run with a corrupted odometry")
    p.add_argument("--no-plots", action="store_true")
    add_learned_arguments(p)
    p.set_defaults(func=cmd_vision)


def verdict(report: dict[str, Any]) -> list[str]:
    """Every figure that missed its target or is missing, in words."""
    failures = []
    for (part, key), bound in TARGETS.items():
        section = report.get(part, {})
        value = section.get(key) if isinstance(section, dict) else None
        if value is None:
            failures.append(
                f"{part}.{key} missing ({section.get('reason') or section.get('failed') or 'not measured'})"
            )
        elif value > bound:
            failures.append(f"{part}.{key} = {value} exceeds {bound}")
    can = report.get("can", {})
    if isinstance(can, dict) and can.get("recall") is not None and can["recall"] < CAN_RECALL:
        failures.append(f"can.recall = {can['recall']} below {CAN_RECALL}")
    if report.get("false_detections", 1) != 0:
        failures.append(f"false_detections = {report.get('false_detections')} (expected 0)")
    return failures


def cmd_vision(args: argparse.Namespace) -> int:
    from services.experiments.harness import RunFailed
    from services.vision.marker_evaluation import MarkerEvaluationConfig, evaluate_markers

    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    json_path = Path(args.json) if args.json else out_dir / "vision.json"
    report: dict[str, Any] = {}
    crashed: list[str] = []
    started = time.monotonic()
    print(f"marker: {args.marker_views} seeded views at 0.8-1.3 m, {args.empty_views} without objects ...", flush=True)
    evaluation = evaluate_markers(
        MarkerEvaluationConfig(views=args.marker_views, empty_views=args.empty_views, seed=args.seed),
        progress=lambda line: print(f"  {line}", flush=True),
    )
    summary = evaluation.summary()
    report["marker"] = summary["marker"]
    report["marker_pnp"] = summary["marker_pnp"]
    report["false_detections"] = summary["false_detections"]
    report["false_detections_by_part"] = {"marker": summary["false_detections"]}
    report["empty_views"] = summary["empty_views"]
    print(f"  marker part took {time.monotonic() - started:.0f} s: {report['marker']}", flush=True)
    from services.experiments.vision_learned import can_part, forearm_part

    for part, run in (("can", can_part), ("forearm", forearm_part)):
        print(f"{part}: seeded views through the noise model ...", flush=True)
        try:
            report[part] = run(args)
        except Exception as exc:  # a part that crashes is named, the others still run
            crashed.append(f"{part}: {type(exc).__name__}: {exc}")
            report[part] = {"available": False, "failed": str(exc)}
        falses = report[part].get("false_detections")
        if isinstance(falses, int):
            report["false_detections"] += falses
            report["false_detections_by_part"][part] = falses
        print(f"  {part}: { ({k: v for k, v in report[part].items() if k not in ('misses', 'tracking')}) }", flush=True)
    closed = None
    if args.no_closed_loop:
        for part in ("slam", "memory"):
            report[part] = {"available": False, "reason": "skipped (--no-closed-loop)"}
    else:
        from services.experiments.vision_closed_loop import run_closed_loop, score_recording, walked_m_default

        try:
            if args.rescore:
                closed = score_recording(Path(args.rescore), walked_m_default(args))
            else:
                print("closed loop: sim + camera + vision + path driver in lockstep ...", flush=True)
                closed = run_closed_loop(args, out_dir)
            report.update(closed.figures)
            if not args.no_rerun:
                from services.experiments.vision_odometry_rerun import rerun

                recording = Path(args.rescore or closed.figures["recording"])
                print(
                    f"SLAM again on {recording.name} with a corrupted odometry (3 % long, 0.02 rad/m) ...", flush=True
                )
                report["slam_corrupted_odometry"] = rerun(recording)
        except (RunFailed, ValueError) as exc:
            crashed.append(str(exc))
            for part in ("slam", "memory"):
                report[part] = {"available": False, "failed": str(exc)}
    failures = verdict(report)
    report["verdict"] = {"passed": not failures and not crashed, "failures": failures, "crashed": crashed}
    json_path.parent.mkdir(parents=True, exist_ok=True)
    json_path.write_text(json.dumps(report, indent=1))
    print(json.dumps({k: v for k, v in report.items() if k != "marker_pnp"}, indent=1))
    print(f"wrote {json_path}")
    if not args.no_plots:
        from services.vision.marker_plot import plot_marker_errors

        paths = [plot_marker_errors(evaluation, out_dir / "vision_marker_errors.png", "HMD marker, noise model on")]
        if closed is not None:
            from services.experiments.vision_closed_loop import plot_closed_loop

            paths += plot_closed_loop(closed, out_dir)
        for path in paths:
            print(f"wrote {path}")
    for line in crashed:
        print(f"surrogate experiment vision: the closed loop failed: {line}", file=sys.stderr)
    for line in failures:
        print(f"surrogate experiment vision: {line}", file=sys.stderr)
    return 0 if not failures and not crashed else 1
