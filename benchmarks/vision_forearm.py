"""Accuracy and speed of the forearm pipeline against the simulator's ground truth (noise on).

Seeded head-camera views of the seated user's resting forearm at 0.6-1.5 m, up to 45° off the
user's forward direction, rendered with ``HeadCamera`` and passed through the camera noise model;
the template (recorded once from the sim) is registered (FPFH + RANSAC + ICP) on the crop placed
from the HMD marker; sequences raise the arm 10-20 cm at the shoulder while ICP tracks it; views
without people count false detections. Then frames per second of registration and of tracking
at 640x480 on one core (``OMP_NUM_THREADS=1``, set here before Open3D loads).

    python benchmarks/vision_forearm.py [--views 100] [--sequences 6] [--empty-views 30] [--seed 0]
        [--rate-frames 10] [--json PATH] [--png PATH]
"""

from __future__ import annotations

import os

os.environ["OMP_NUM_THREADS"] = "1"  # one core, before numpy/Open3D start their thread pools
os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import json
import time
from pathlib import Path

import numpy as np

from services.vision.forearm.evaluation import (
    ForearmEvaluationConfig,
    NoisyFrames,
    crop_from_marker,
    evaluate_forearm,
)
from services.vision.forearm.plot import plot_forearm_errors
from services.vision.forearm.registration import ForearmRegistration
from services.vision.forearm.template_recording import record_template
from services.vision.forearm.tracker import ForearmTracker
from services.vision.forearm.views import ForearmScene, place_facing_forearm
from services.vision.markers import MarkerDetector

RESULTS = Path(__file__).resolve().parent / "results"
DEFAULT_JSON = RESULTS / "vision_forearm.json"
DEFAULT_PNG = Path("out") / "vision_forearm_errors.png"
TARGET_MM = 20.0


def measure_rate(frames_count: int, seed: int) -> dict[str, float]:
    """Median time of ``tracker.update`` from a depth frame (back-projection and crop included):
    a fresh registration, then tracking on the next frame of the same view."""
    scene = ForearmScene()
    rng = np.random.default_rng(seed + 1000)
    try:
        template = record_template(scene)
        tracker = ForearmTracker(ForearmRegistration().fit(template))
        frames = NoisyFrames(scene, ForearmEvaluationConfig().noise.model_copy(update={"seed": seed}))
        detector = MarkerDetector()
        register_s, track_s = [], []
        for _ in range(frames_count):
            place_facing_forearm(scene, rng, (0.6, 1.5), 45.0)
            crop = crop_from_marker(scene, frames, detector)
            _, first = frames.grab()
            _, second = frames.grab()
            tracker.reset()
            start = time.perf_counter()
            found = tracker.update(first, scene.intrinsics, crop)
            register_s.append(time.perf_counter() - start)
            if found:
                start = time.perf_counter()
                tracker.update(second, scene.intrinsics, crop)
                track_s.append(time.perf_counter() - start)
    finally:
        scene.close()
    return {
        "forearm_register_fps": round(1.0 / float(np.median(register_s)), 2),
        "forearm_track_fps": round(1.0 / float(np.median(track_s)), 1) if track_s else 0.0,
        "forearm_register_ms_p95": round(float(np.percentile(register_s, 95)) * 1e3, 1),
        "forearm_track_ms_p95": round(float(np.percentile(track_s, 95)) * 1e3, 1) if track_s else 0.0,
        "rate_frames": frames_count,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--views", type=int, default=100, help="seeded single views of the resting forearm")
    parser.add_argument("--sequences", type=int, default=6, help="arm-raise sequences tracked with ICP")
    parser.add_argument("--empty-views", type=int, default=30, help="seeded views without people")
    parser.add_argument("--seed", type=int, default=0, help="seeds the poses, the camera noise and RANSAC")
    parser.add_argument("--rate-frames", type=int, default=10, help="views timed for the speed figures; 0 = skip")
    parser.add_argument("--json", type=Path, default=DEFAULT_JSON, help=f"figures (default {DEFAULT_JSON})")
    parser.add_argument("--png", type=Path, default=DEFAULT_PNG, help=f"error plots (default {DEFAULT_PNG})")
    args = parser.parse_args(argv)

    config = ForearmEvaluationConfig(
        views=args.views, sequences=args.sequences, empty_views=args.empty_views, seed=args.seed
    )
    evaluation = evaluate_forearm(config, progress=print)
    figures = evaluation.summary()
    if args.rate_frames > 0:
        figures["rate"] = measure_rate(args.rate_frames, args.seed)
    figures["seconds"] = round(evaluation.seconds, 1)
    figures["config"] = config.model_dump(mode="json", exclude={"noise"})

    print(f"\n{'condition':<34}{'median mm':>10}{'p95 mm':>8}{'median °':>10}{'p95 °':>7}{'found':>7}{'frames':>8}")
    for key, label in (
        ("forearm", "registered, 0.6-1.5 m, ±45°"),
        ("forearm_tracking", "tracked while raised 10-20 cm"),
    ):
        row = figures[key]
        print(
            f"{label:<34}{row.get('median_mm', float('nan')):>10.2f}{row.get('p95_mm', float('nan')):>8.2f}"
            f"{row.get('median_deg', float('nan')):>10.2f}{row.get('p95_deg', float('nan')):>7.2f}"
            f"{row['detection_rate'] * 100:>6.0f}%{row['frames']:>8}"
        )
    print(f"{'target':<34}{TARGET_MM:>10.1f}{TARGET_MM:>8.1f}")
    print(
        f"false detections in {figures['empty_views']} views without people: {figures['false_detections']} "
        f"(crop from the HMD marker), {figures['false_detections_coarse_crop']} (coarse crop)"
    )
    if "rate" in figures:
        rate = figures["rate"]
        print(f"one core, 640x480: register {rate['forearm_register_fps']} fps, track {rate['forearm_track_fps']} fps")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(figures, indent=2) + "\n")
    print(f"figures -> {args.json}; plot -> {plot_forearm_errors(evaluation, args.png, TARGET_MM)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
