"""Frames per second of the vision pipelines at 640x480 on one core (markers part).

- ``marker_fps``: the marker pipeline (:class:`services.vision.markers.MarkerDetector`: ArUco
  detection, sub-pixel corners, both IPPE poses, depth plane fit, ambiguity) on noisy frames of
  the HMD marker at 0.8-1.3 m, the median of ``--repeats`` runs over the same frames;
- ``marker_fps_no_marker``: the same on frames without any marker (detection only);
- ``camera_noise_fps``: the camera noise model alone (still camera; not a vision figure, but the
  camera service pays it on every frame).

- ``slam_fps``: one SLAM update (:class:`services.vision.slam.tracker.RgbdSlam`: Open3D
  point-to-plane odometry at 320x240 against the keyframe, the filter) on noisy frames along a
  walked path;
- ``service_fps``: the whole ``surrogate vision`` beside ``surrogate sim --rtf 1`` and
  ``surrogate camera`` in real time (no lockstep), on the experiment harness, for
  ``--service-seconds`` of sim time: the frames vision published per second of sim time, with
  ``service_frames_fraction`` = vision's frames / the camera's frames (1.0: every camera frame)
  and ``camera_fps`` (what the camera delivered); ``measured_fps.<object>``: the frames per
  second in which each object was measured (not carried: the heavy detectors run at their own
  pace, :mod:`services.vision.detector_worker`); the stack's log is kept beside the JSON
  (``PATH`` with ``.stack.log``); ``service_cpu_ms_per_frame``: the vision process's CPU time per frame it processed (its closing log line; every thread of it, the heavy
  detectors' child processes apart), the figure that says whether it fits beside the sim and the
  camera on two cores (≲ 25-30 ms at 15 fps). ``--vision-args`` passes flags to
  ``surrogate vision`` (default: none, so every detector runs); the robot starts 1.2 m in front of
  the seated user, facing the HMD marker (as the SLAM closed loop).

Each figure is frames per wall-clock second; ``*_cpu`` is frames per CPU second of this process,
less sensitive to other work on the shared cores.

OpenCV is limited to one thread (``cv2.setNumThreads(1)``; Open3D's own threads are not limited).
Rendering is not timed in the per-pipeline figures.

    python benchmarks/vision_rate.py [--frames 20] [--repeats 5] [--service-seconds 20] [--json PATH]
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
TARGETS = {"marker_fps": 30.0, "service_fps": 15.0}


def _slam_frames(count: int) -> tuple[list[object], object]:
    from services.camera.noise_config import CameraNoiseConfig
    from tests.slam_path import path_frames, walk

    scene = MarkerScene()
    try:
        poses = walk([(0.02 * count, 0.0)], 0.02, 0.04)[:count]
        return list(path_frames(scene, poses, noise=CameraNoiseConfig())), scene.intrinsics
    finally:
        scene.close()


def service_rate(sim_seconds: float, vision_args: list[str], keep_log: Path | None = None) -> dict[str, object]:
    """Sim (real time, planar base), camera and vision on the harness; counts from the recording.
    ``keep_log``: where to copy the stack's log (the run's directory is temporary)."""
    import tempfile

    from schemas.registry import topic
    from services.experiments.harness import RunContext, RunSpec, read_recording, run_stack, service
    from services.experiments.vision_closed_loop import START

    x, y, yaw = START

    with tempfile.TemporaryDirectory() as tmp:
        spec = RunSpec(
            name="vision_rate",
            out_dir=Path(tmp),
            services={
                "camera": service("surrogate", "camera"),
                "vision": service("surrogate", "vision", *vision_args, ready_timeout_s=120.0),
                "sim": service(
                    "surrogate",
                    "sim",
                    "--base-mode",
                    "planar",
                    "--robot-x",
                    str(x),
                    "--robot-y",
                    str(y),
                    "--robot-yaw",
                    str(yaw),
                    "--rtf",
                    "1",
                    depends_on=("router", "recorder", "camera", "vision"),
                ),
            },
            lockstep=False,
        )

        def done(ctx: RunContext) -> bool:
            return ctx.clock.now_s() >= sim_seconds + 2.0

        outcome = run_stack(spec, done)
        rgb, pose = topic("sim/camera/rgb").name, topic("vision/camera_pose").name
        detections_key = topic("vision/detections").name
        stamps: dict[str, list[int]] = {rgb: [], pose: []}
        measured: dict[str, set[int]] = {}
        for item in read_recording(outcome.recording, {*stamps, detections_key}):
            stamp = item.message.header.stamp_ns  # type: ignore[attr-defined]
            if stamp < 2e9:  # the start-up
                continue
            if item.topic == detections_key:
                for d in item.message.detections:  # type: ignore[attr-defined]
                    at = d.measured_at.to_ns() if d.measured_at is not None else stamp
                    measured.setdefault(d.object_id, set()).add(at)
            else:
                stamps[item.topic].append(stamp)
        seconds = sim_seconds
        cpu = _service_cpu_ms(outcome.log_file)
        if keep_log is not None:
            keep_log.parent.mkdir(parents=True, exist_ok=True)
            keep_log.write_bytes(outcome.log_file.read_bytes())
        camera = len(stamps[rgb])
        vision = len(set(stamps[pose]) & set(stamps[rgb]))
        return {
            "service_fps": round(vision / seconds, 2),
            "camera_fps": round(camera / seconds, 2),
            "service_frames_fraction": round(vision / camera, 3) if camera else 0.0,
            "service_real_time_factor": round(outcome.real_time_factor, 3),
            "measured_fps": {name: round(len(at) / seconds, 2) for name, at in sorted(measured.items())},
            "service_sim_seconds": seconds,
            "service_cpu_ms_per_frame": cpu,
        }


def _service_cpu_ms(log_file: Path) -> float | None:
    """The vision service's own figure from its closing log line: its process's CPU time per
    frame [ms] (every thread of the process, the heavy detectors' child processes apart)."""
    import re

    pattern = re.compile(r"(\d+) frames processed \(([\d.]+) ms each, ([\d.]+) ms CPU each\)")
    found = [m for line in log_file.read_text(errors="replace").splitlines() if (m := pattern.search(line))]
    return float(found[-1].group(3)) if found else None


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
    parser.add_argument("--service-seconds", type=float, default=20.0, help="sim seconds of the service run")
    parser.add_argument("--no-service", action="store_true", help="skip service_fps (no stack)")
    parser.add_argument("--no-pipelines", action="store_true", help="only service_fps (skip the per-pipeline rates)")
    parser.add_argument("--vision-args", default="", help="flags for surrogate vision, e.g. '--detectors marker'")
    args = parser.parse_args(argv)
    if args.no_pipelines:
        only: dict[str, object] = {
            **service_rate(args.service_seconds, args.vision_args.split(), args.json.with_suffix(".stack.log")),
            "targets": TARGETS,
        }
        only.update(vision_args=args.vision_args, load_average_1min=round(os.getloadavg()[0], 1))
        print(json.dumps(only, indent=1))
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(only, indent=2) + "\n")
        print(f"wrote {args.json}")
        return 0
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
    from services.vision.slam.tracker import RgbdSlam

    slam_frames, slam_intrinsics = _slam_frames(args.frames)
    for _ in range(args.repeats):
        slam = RgbdSlam()
        start, start_cpu = time.perf_counter(), time.process_time()
        for f in slam_frames:
            slam.update(f.stamp_ns, f.depth, slam_intrinsics, f.odom_from_camera)  # type: ignore[attr-defined, arg-type]
        runs.setdefault("slam_fps", []).append(len(slam_frames) / (time.perf_counter() - start))
        runs.setdefault("slam_fps_cpu", []).append(len(slam_frames) / (time.process_time() - start_cpu))
    medians = {key: round(statistics.median(values), 1) for key, values in runs.items()}
    service_figures = (
        {}
        if args.no_service
        else service_rate(args.service_seconds, args.vision_args.split(), args.json.with_suffix(".stack.log"))
    )
    figures: dict[str, object] = {
        **medians,
        **service_figures,
        "markers_found": f"{found}/{len(noisy)}",
        "targets": TARGETS,
        "runs": {key: [round(v, 1) for v in values] for key, values in runs.items()},
        "resolution": "640x480",
        "machine_note": "2 shared cores, cv2.setNumThreads(1); medians of the runs",
    }
    print(f"{'figure':<24}{'median':>9}{'target':>9}   runs")
    for key, values in runs.items():
        print(f"{key:<24}{medians[key]:>9}{TARGETS.get(key, '')!s:>9}   {[round(v, 1) for v in values]}")
    for key, value in service_figures.items():
        print(f"{key:<24}{value!s:>9}{TARGETS.get(key, '')!s:>9}")
    print(f"markers found in the timed frames: {found}/{len(noisy)}")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(figures, indent=2) + "\n")
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
