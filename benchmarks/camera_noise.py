"""Milliseconds per 640x480 frame of the camera noise model (``apply_camera_noise``).

Four cases: the head still, and turning at ``--turn-radps`` (0.3 rad/s about the optical y axis,
a pan: ~3.5 px of blur at the image corners over the 15 ms exposure, so 5 blur samples), each
with one thread (``OPENBLAS_NUM_THREADS=1``, ``cv2.setNumThreads(1)``) and with the default
threading. Each threading runs in its own process (OpenBLAS reads its thread count when it is
loaded); both time the same rendered frames (``MarkerScene`` views of the room at 0.8-1.3 m, so
real depth edges, shadows and grazing floor), every frame ``--repeats`` times with its own stamp.

Figures per case: the median, 90th percentile and minimum of wall-clock ms per frame, and the
median and minimum of the process's CPU ms per frame (all its threads; less sensitive to other
work on the shared cores than wall clock, but not immune to it: caches and memory bandwidth are
shared too). The minimum is the least disturbed frame, the closest this machine gets to a quiet
core. The load average before and after is recorded:
on a loaded machine the wall-clock figures are the machine's, not the model's.

``--source DIR`` times the noise model of another checkout with the same API (e.g. ``/work/main``
before a change), on the same frames, for a before/after under the same load.

    python benchmarks/camera_noise.py [--frames 6] [--repeats 5] [--source DIR] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

DEFAULT_JSON = Path(__file__).resolve().parent / "results" / "camera_noise.json"
REPO = Path(__file__).resolve().parent.parent
TARGET_MS = 25.0  # one core, beside a ~45 ms render, inside the camera's 66 ms period at 15 Hz
THREADINGS = ("one", "default")


def render_frames(path: Path, frames: int, seed: int) -> None:
    """Render ``frames`` views of the room facing the HMD marker into ``path`` (npz)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    import numpy as np

    from services.vision.marker_views import MarkerScene, place_facing_marker

    rng = np.random.default_rng(seed)
    scene = MarkerScene()
    try:
        rgbs, depths = [], []
        for _ in range(frames):
            place_facing_marker(scene, rng, (0.8, 1.3), 30.0)
            view = scene.render()
            rgbs.append(view.rgb)
            depths.append(view.depth)
        np.savez(path, rgb=np.stack(rgbs), depth=np.stack(depths), camera_matrix=scene.intrinsics.matrix())
    finally:
        scene.close()


def time_frames(path: Path, threading: str, repeats: int, turn_radps: float) -> dict[str, dict[str, float]]:
    """In this process: the figures of the still and turning cases on the frames in ``path``."""
    import cv2
    import numpy as np

    from services.camera.noise import CameraMotion, apply_camera_noise

    if threading == "one":
        cv2.setNumThreads(1)
    frames = np.load(path)
    rgbs, depths, k = frames["rgb"], frames["depth"], frames["camera_matrix"]
    motions = {"still": None, "turning": CameraMotion(angular_radps=np.array([0.0, turn_radps, 0.0]))}
    figures: dict[str, dict[str, float]] = {}
    for case, motion in motions.items():
        apply_camera_noise(rgbs[0], depths[0], k, 0, None, motion)  # warm the caches
        wall_ms, cpu_ms = [], []
        for repeat in range(repeats):
            for index in range(len(rgbs)):
                stamp_ns = (repeat * len(rgbs) + index + 1) * 66_666_667
                start, start_cpu = time.perf_counter(), time.process_time()
                apply_camera_noise(rgbs[index], depths[index], k, stamp_ns, None, motion)
                wall_ms.append((time.perf_counter() - start) * 1e3)
                cpu_ms.append((time.process_time() - start_cpu) * 1e3)
        figures[case] = {
            "median_ms": round(statistics.median(wall_ms), 2),
            "p90_ms": round(float(np.percentile(wall_ms, 90)), 2),
            "median_cpu_ms": round(statistics.median(cpu_ms), 2),
            "min_ms": round(min(wall_ms), 2),  # the least disturbed frame: closest to a quiet core
            "min_cpu_ms": round(min(cpu_ms), 2),
            "frames_timed": len(wall_ms),
            "cv2_threads": cv2.getNumThreads(),
        }
    return figures


def run_worker(
    frames_path: Path, threading: str, repeats: int, turn_radps: float, source: Path
) -> dict[str, dict[str, float]]:
    """Time one threading in a fresh process whose ``services`` package comes from ``source``."""
    env = dict(os.environ, PYTHONPATH=str(source))
    if threading == "one":
        env.update(OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    else:
        for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS"):
            env.pop(name, None)
    command = [sys.executable, __file__, "--worker", threading, "--frames-file", str(frames_path)]
    command += ["--repeats", str(repeats), "--turn-radps", str(turn_radps)]
    done = subprocess.run(command, env=env, cwd=source, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"the {threading}-thread worker failed:\n{done.stderr}")
    figures: dict[str, dict[str, float]] = json.loads(done.stdout.strip().splitlines()[-1])
    return figures


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=6, help="distinct rendered frames")
    parser.add_argument("--repeats", type=int, default=5, help="times each frame is noised (new stamp each time)")
    parser.add_argument("--turn-radps", type=float, default=0.3, help="the head's turn rate of the moving case")
    parser.add_argument("--seed", type=int, default=0, help="seed of the rendered views")
    parser.add_argument("--source", type=Path, default=REPO, help="checkout whose noise model is timed")
    parser.add_argument("--json", type=Path, default=DEFAULT_JSON, help=f"figures (default {DEFAULT_JSON})")
    parser.add_argument("--worker", choices=THREADINGS, help=argparse.SUPPRESS)
    parser.add_argument("--frames-file", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.frames < 1 or args.repeats < 1:
        parser.error(f"--frames ({args.frames}) and --repeats ({args.repeats}) must be at least 1")
    if args.worker:
        print(json.dumps(time_frames(args.frames_file, args.worker, args.repeats, args.turn_radps)))
        return 0
    source = args.source.resolve()
    if not (source / "services" / "camera" / "noise.py").is_file():
        parser.error(f"--source {source} has no services/camera/noise.py")
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory() as scratch:
        frames_path = Path(scratch) / "frames.npz"
        render_frames(frames_path, args.frames, args.seed)
        cases = {
            threading: run_worker(frames_path, threading, args.repeats, args.turn_radps, source)
            for threading in THREADINGS
        }
    load_after = os.getloadavg()
    print(
        f"{'case':<10}{'threads':<9}{'median ms':>10}{'p90 ms':>9}{'min ms':>9}{'cpu ms':>9}{'min cpu':>9}{'target':>9}"
    )
    for threading, by_motion in cases.items():
        for motion, figure in by_motion.items():
            target = f"{TARGET_MS:g}" if threading == "one" else ""
            print(
                f"{motion:<10}{threading:<9}{figure['median_ms']:>10.1f}{figure['p90_ms']:>9.1f}{figure['min_ms']:>9.1f}"
                f"{figure['median_cpu_ms']:>9.1f}{figure['min_cpu_ms']:>9.1f}{target:>9}"
            )
    print(f"load average (1 min) before {load_before[0]:.1f}, after {load_after[0]:.1f} on {os.cpu_count()} cores")
    result = {
        "cases": cases,
        "target_median_ms_one_thread": TARGET_MS,
        "resolution": "640x480",
        "frames": args.frames,
        "repeats": args.repeats,
        "turn_radps": args.turn_radps,
        "source": str(source),
        "load_average_before": [round(v, 2) for v in load_before],
        "load_average_after": [round(v, 2) for v in load_after],
        "cores": os.cpu_count(),
        "machine_note": "shared cores: wall-clock medians include other work; cpu ms is this process's",
    }
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
