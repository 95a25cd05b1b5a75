"""The textured can without a marker against ground truth, and its speed (one core, 640x480).

- ``can.{median_mm,p95_mm,recall}``: position error of the can's centre and the fraction of views
  it is found in, over seeded views at 0.5-1.2 m (the can wholly in view, the two distractor cans
  on the desk beside it); targets 10 mm (p95) and 95 %;
- ``false_detections``: detections that are not the can, over the same views, views with only
  the distractors in sight and views of the room without any can; target 0;
- ``can_fps``: frames per second of the tracker following the can while the robot backs away
  (search windows), ``can_detect_fps`` of whole-frame detection; medians of ``--repeats`` runs,
  OpenCV on one thread, rendering not timed.

    python benchmarks/vision_can.py [--views 200 --distractor-views 40 --empty-views 40] [--json PATH]

Writes the figures to ``--json`` and a figure (error and recall against distance) beside it (.png).
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import statistics
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import cv2
import numpy as np

from services.camera.noise_config import CameraNoiseConfig
from services.vision.textured.detector import CanDetector
from services.vision.textured.eval_scene import EvaluationRig, seeded_can_views, stage_can_view
from services.vision.textured.evaluation import ViewRecord, evaluate
from services.vision.textured.model import build_can_model, load_can_model
from services.vision.textured.tracker import CanTracker

DEFAULT_JSON = Path(__file__).resolve().parent / "results" / "vision_can.json"
TARGETS = {"can.p95_mm": 10.0, "can.recall": 0.95, "false_detections": 0, "can_fps": 15.0}


def tracking_frames(rig: EvaluationRig, n_frames: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Frames of the robot backing away from the can, 1 cm and 0.3° per frame (rendered once)."""
    view = seeded_can_views(1, seed, distance_m=(0.7, 0.7))[0]
    stage_can_view(rig, view)
    frames = []
    base = [rig.model.jnt_qposadr[rig.model.joint(n).id] for n in ("base_x", "base_y", "base_yaw")]
    heading = rig.data.qpos[base[2]]
    for _ in range(n_frames):
        frames.append(rig.render())
        rig.data.qpos[base[0]] -= 0.01 * np.cos(heading)
        rig.data.qpos[base[1]] -= 0.01 * np.sin(heading)
        rig.data.qpos[base[2]] += np.deg2rad(0.3)
    return frames


def fps(detector: CanDetector, rig: EvaluationRig, frames, track: bool) -> tuple[float, float]:
    """``(frames per second, fraction of frames with a detection)``."""
    tracker = CanTracker(detector)
    found = 0
    t0 = time.perf_counter()
    for rgb, depth in frames:
        result = tracker.update(rgb, depth, rig.intrinsics) if track else detector.detect(rgb, depth, rig.intrinsics)
        found += bool(result.detections)
    return len(frames) / (time.perf_counter() - t0), found / len(frames)


def plot(records: list[ViewRecord], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    can = [r for r in records if r.kind == "can"]
    d = np.array([r.distance_m for r in can])
    e = np.array([r.error_mm for r in can])
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    ax1.semilogy(d[np.isfinite(e)], np.maximum(e[np.isfinite(e)], 1e-3), "o", ms=3)
    ax1.axhline(10.0, color="r", ls="--", label="target 10 mm")
    ax1.set(xlabel="camera to can [m]", ylabel="position error [mm]", title="can centre error (found views)")
    ax1.legend()
    bins = np.linspace(0.5, 1.2, 8)
    centres = (bins[:-1] + bins[1:]) / 2
    recall = [
        np.mean(np.isfinite(e[(d >= a) & (d < b)])) if np.any((d >= a) & (d < b)) else np.nan
        for a, b in itertools.pairwise(bins)
    ]
    ax2.bar(centres, recall, width=0.08)
    ax2.axhline(0.95, color="r", ls="--", label="target 95 %")
    ax2.set(xlabel="camera to can [m]", ylabel="recall", ylim=(0, 1.05), title="recall by distance")
    ax2.legend(loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--views", type=int, default=200, help="views of the can")
    parser.add_argument("--distractor-views", type=int, default=40, help="views with only the distractors")
    parser.add_argument("--empty-views", type=int, default=40, help="views of the room without cans")
    parser.add_argument("--seed", type=int, default=0, help="seed of the views")
    parser.add_argument(
        "--no-noise", action="store_true", help="noise-free renders (default: the camera's noise model on)"
    )
    parser.add_argument("--model", type=Path, help="a can model .npz (default: build one, 240 views)")
    parser.add_argument("--frames", type=int, default=30, help="frames per speed run")
    parser.add_argument("--repeats", type=int, default=3, help="speed runs; medians are reported")
    parser.add_argument("--json", type=Path, default=DEFAULT_JSON, help=f"figures (default {DEFAULT_JSON})")
    args = parser.parse_args(argv)
    cv2.setNumThreads(1)
    if args.model is None:
        with tempfile.TemporaryDirectory() as tmp:
            model = load_can_model(build_can_model(n_views=240, seed=0).save(Path(tmp) / "can.npz"))
    else:
        model = load_can_model(args.model)
    detector = CanDetector().fit(model)
    noise = None if args.no_noise else CameraNoiseConfig(seed=args.seed)
    rig = EvaluationRig(distractors=True, noise=noise)
    t0 = time.perf_counter()
    figures, records = evaluate(
        detector, args.views, args.distractor_views, args.empty_views, args.seed, rig, progress=True
    )
    evaluation_s = time.perf_counter() - t0
    frames = tracking_frames(rig, args.frames, args.seed)
    track_runs = [fps(detector, rig, frames, track=True) for _ in range(args.repeats)]
    detect_runs = [fps(detector, rig, frames, track=False) for _ in range(args.repeats)]
    rig.close()
    can = figures["can"]
    assert isinstance(can, dict)
    figures.update(
        {
            "can_fps": round(statistics.median(r[0] for r in track_runs), 2),
            "can_detect_fps": round(statistics.median(r[0] for r in detect_runs), 2),
            "tracking_found_fraction": track_runs[0][1],
            "runs": {
                "can_fps": [round(r[0], 2) for r in track_runs],
                "can_detect_fps": [round(r[0], 2) for r in detect_runs],
            },
            "targets": TARGETS,
            "model": {"features": len(model.descriptors), "views": model.n_views, "seed": model.seed},
            "seed": args.seed,
            "evaluation_s": round(evaluation_s, 1),
            "noise": None if noise is None else noise.model_dump(),
            "machine_note": "2 shared cores, Mesa software rendering (EGL), OpenCV on one thread",
        }
    )
    rows = [
        ("can median [mm]", f"{can['median_mm']:.2f}", ""),
        ("can p95 [mm]", f"{can['p95_mm']:.2f}", "10"),
        ("can recall", f"{can['recall']:.3f}", "0.95"),
        ("false detections", str(figures["false_detections"]), "0"),
        ("can_fps (tracking)", str(figures["can_fps"]), ""),
        ("can_detect_fps", str(figures["can_detect_fps"]), ""),
    ]
    print(f"{'figure':<22}{'value':>10}{'target':>10}")
    for name, value, target in rows:
        print(f"{name:<22}{value:>10}{target:>10}")
    print(
        f"views: {can['n_views']} with the can, {figures['n_distractor_views']} distractors only, {figures['n_empty_views']} empty"
    )
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(figures, indent=2) + "\n")
    png = args.json.with_suffix(".png")
    plot(records, png)
    print(f"wrote {args.json} and {png}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
