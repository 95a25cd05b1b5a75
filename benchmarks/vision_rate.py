"""Frames per second of the vision pipelines at 640x480 on one core (markers part).

- ``marker_fps``: the marker pipeline (:class:`services.vision.markers.MarkerDetector`: ArUco
  detection, sub-pixel corners, both IPPE poses, depth plane fit, ambiguity) on noisy frames of
  the HMD marker at 0.8-1.3 m, the median of ``--repeats`` runs over the same frames;
- ``marker_fps_no_marker``: the same on frames without any marker (detection only);
- ``camera_noise_fps``: the camera noise model alone (still camera; not a vision figure, but the
  camera service pays it on every frame).

Each figure is frames per wall-clock second; ``*_cpu`` is frames per CPU second of this process,
less sensitive to other work on the shared cores.

OpenCV is limited to one thread (``cv2.setNumThreads(1)``). Rendering is not timed. The whole
service's ``service_fps`` is not measured yet (the vision service does not exist yet).

    python benchmarks/vision_rate.py [--frames 20] [--repeats 5] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from collections.abc import Callable
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import cv2
import numpy as np

from services.camera.noise import apply_camera_noise
from services.vision.marker_views import MarkerScene, place_facing_marker, place_without_marker
from services.vision.markers import MarkerDetector

DEFAULT_JSON = Path(__file__).resolve().parent / "results" / "vision_rate.json"
TARGETS = {"marker_fps": 30.0}


def _rate(
    frames: list[tuple[np.ndarray, np.ndarray]], work: Callable[[np.ndarray, np.ndarray, int], object]
) -> tuple[float, float]:
    """Frames per wall-clock second and per CPU second of this process."""
    start, start_cpu = time.perf_counter(), time.process_time()
    for index, (rgb, depth) in enumerate(frames):
        work(rgb, depth, index)
    return len(frames) / (time.perf_counter() - start), len(frames) / (time.process_time() - start_cpu)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=20, help="distinct rendered frames per kind")
    parser.add_argument("--repeats", type=int, default=5, help="timed runs over the frames; medians are reported")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, default=DEFAULT_JSON, help=f"figures (default {DEFAULT_JSON})")
    args = parser.parse_args(argv)
    cv2.setNumThreads(1)
    rng = np.random.default_rng(args.seed)
    scene = MarkerScene()
    k = scene.intrinsics.matrix()
    clean, noisy, empty = [], [], []
    try:
        for index in range(args.frames):
            place_facing_marker(scene, rng, (0.8, 1.3), 30.0)
            view = scene.render()
            clean.append((view.rgb, view.depth))
            noisy.append(apply_camera_noise(view.rgb, view.depth, k, index))
            place_without_marker(scene, rng)
            view = scene.render()
            empty.append(apply_camera_noise(view.rgb, view.depth, k, args.frames + index))
    finally:
        scene.close()
    detector = MarkerDetector()
    intrinsics = scene.intrinsics
    found = sum(len(detector.detect(rgb, depth, intrinsics)) for rgb, depth in noisy)
    work: dict[str, tuple[list[tuple[np.ndarray, np.ndarray]], Callable[[np.ndarray, np.ndarray, int], object]]] = {
        "marker_fps": (noisy, lambda rgb, depth, _i: detector.detect(rgb, depth, intrinsics)),
        "marker_fps_no_marker": (empty, lambda rgb, depth, _i: detector.detect(rgb, depth, intrinsics)),
        "camera_noise_fps": (clean, lambda rgb, depth, i: apply_camera_noise(rgb, depth, k, i)),
    }
    runs: dict[str, list[float]] = {}
    for _ in range(args.repeats):
        for key, (frames, job) in work.items():
            wall, cpu = _rate(frames, job)
            runs.setdefault(key, []).append(wall)
            runs.setdefault(f"{key}_cpu", []).append(cpu)
    medians = {key: round(statistics.median(values), 1) for key, values in runs.items()}
    figures: dict[str, object] = {
        **medians,
        "markers_found": f"{found}/{len(noisy)}",
        "targets": TARGETS,
        "runs": {key: [round(v, 1) for v in values] for key, values in runs.items()},
        "resolution": "640x480",
        "machine_note": "2 shared cores, cv2.setNumThreads(1); medians of the runs",
    }
    print(f"{'figure':<24}{'median':>9}{'target':>9}   runs")
    for key, values in runs.items():
        print(f"{key:<24}{medians[key]:>9}{TARGETS.get(key, '')!s:>9}   {[round(v, 1) for v in values]}")
    print(f"markers found in the timed frames: {found}/{len(noisy)}")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(figures, indent=2) + "\n")
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
