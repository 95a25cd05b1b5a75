"""Where the vision service's time goes per frame (cProfile of the frame loop), and what its
heavy detectors cost in their worker processes.

Renders ``--frames`` noisy 640x480 frames of the seated user at ~1 m (the HMD marker and the
right forearm in view; the can on the desk in a second set of frames), publishes them as the
camera and the sim would on the in-process bus (the same JSON encode/decode as on the wire), and
runs :class:`services.vision.main.VisionNode` over them, one ``step`` per frame, in real-time
mode (heavy detectors on their workers, taken when done). The frame loop (the main thread) is
profiled; the workers are timed by their own counters.

- ``main_ms.<stage>``: CPU milliseconds of the frame loop's thread per frame in each stage
  (cumulative ``time.thread_time`` of the stage's function over the frames; on this shared
  machine wall-clock figures measure the other work as much as vision's): ``decode_wire`` (JSON and base64 of the three
  messages), ``decode_frame`` (bytes to arrays, checks), ``slam``, ``markers``, ``carry`` (heavy
  results into the frame), ``publish`` (encoding the four outputs), ``step_total``;
- ``heavy_ms.<detector>``: mean wall-clock milliseconds per frame a heavy detector took on its
  worker (niced: it waits for everything else), ``heavy_cpu_ms`` its thread's CPU time, and
  ``heavy_frames.<detector>``: how many frames it processed of the ``--frames``;
- ``step_process_cpu_ms``: the process's CPU time per ``step`` (every thread of the service's
  process, so Open3D's own threads too; the heavy detectors' child processes are not in it).

    python benchmarks/vision_profile.py [--frames 30] [--json PATH] [--pstats PATH]
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import pstats
import sys
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np

DEFAULT_JSON = Path(__file__).resolve().parent / "results" / "vision_profile.json"
STAGES = {
    "decode_wire": ("subscription.py", "drain"),
    "decode_frame": ("frame_inputs.py", "decode_frame"),
    "slam": ("tracker.py", "update"),
    "markers": ("markers.py", "detect"),
    "carry": ("carried.py", "carry"),
    "publish": ("main.py", "publish"),
    "step_total": ("main.py", "step"),
}


def user_frames(count: int) -> list[tuple[np.ndarray, np.ndarray]]:
    from services.camera.noise import apply_camera_noise
    from services.camera.noise_config import CameraNoiseConfig
    from services.vision.forearm.views import ForearmScene, view_forearm_from

    scene = ForearmScene()
    try:
        k = scene.intrinsics.matrix()
        frames = []
        for i in range(count):
            view_forearm_from(scene, 1.0 + 0.003 * i, 0.0, np.array([320.0 + i, 360.0]))
            view = scene.render()
            frames.append(apply_camera_noise(view.rgb, view.depth, k, (i + 1) * 66_666_667, CameraNoiseConfig()))
        return frames
    finally:
        scene.close()


def cumulative_ms(stats: pstats.Stats, file_suffix: str, function: str) -> float:
    total = 0.0
    for (filename, _line, name), row in stats.stats.items():  # type: ignore[attr-defined]
        if name == function and filename.endswith(file_suffix):
            total += row[3]
    return 1000.0 * total


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=30)
    parser.add_argument("--detectors", default="marker,can,forearm")
    parser.add_argument("--json", type=Path, default=DEFAULT_JSON)
    parser.add_argument("--seconds-per-frame", type=float, default=1 / 15, help="the camera's period [s] (wall)")
    parser.add_argument("--pstats", type=Path, help="also write the raw profile here (python -m pstats PATH)")
    args = parser.parse_args(argv)

    from services.memory_bus import MemoryBus
    from services.vision.config import VisionConfig
    from services.vision.main import VisionNode
    from tests.test_vision_service import PERIOD_NS, Camera

    frames = user_frames(args.frames)
    bus = MemoryBus()
    node = VisionNode(bus, VisionConfig(detectors=args.detectors))
    camera = Camera(bus)
    # warm up: the heavy detectors load their model files on their first frame
    camera.frame(PERIOD_NS, *frames[0])
    node.step()
    for worker in node.heavy.workers:
        worker.wait(120.0)
    base_jobs = {w.name: (w.jobs_done, w.seconds, w.cpu_seconds) for w in node.heavy.workers}
    profile = cProfile.Profile(time.thread_time)  # the frame loop's own CPU time, not the machine's queue
    started = time.perf_counter()
    step_cpu = 0.0
    for i, (rgb, depth) in enumerate(frames[1:], start=2):
        camera.frame(i * PERIOD_NS, rgb, depth)
        profile.enable()
        cpu = time.process_time()
        node.step()
        step_cpu += time.process_time() - cpu
        profile.disable()
        time.sleep(max(0.0, started + (i - 1) * args.seconds_per_frame - time.perf_counter()))  # the camera's 15 Hz
    wall = time.perf_counter() - started
    node.close()
    n = len(frames) - 1
    stats = pstats.Stats(profile)
    if args.pstats:
        stats.dump_stats(str(args.pstats))
    figures: dict[str, object] = {
        "frames": n,
        "detectors": args.detectors,
        "main_ms": {stage: round(cumulative_ms(stats, *where) / n, 2) for stage, where in STAGES.items()},
        "step_process_cpu_ms": round(1000 * step_cpu / n, 2),
        "heavy_ms": {
            w.name: round(1000 * (w.seconds - base_jobs[w.name][1]) / max(w.jobs_done - base_jobs[w.name][0], 1), 1)
            for w in node.heavy.workers
        },
        "heavy_cpu_ms": {
            w.name: round(1000 * (w.cpu_seconds - base_jobs[w.name][2]) / max(w.jobs_done - base_jobs[w.name][0], 1), 1)
            for w in node.heavy.workers
        },
        "heavy_frames": {w.name: w.jobs_done - base_jobs[w.name][0] for w in node.heavy.workers},
        "wall_s": round(wall, 2),
        "load_average_1min": os.getloadavg()[0],
    }
    print(json.dumps(figures, indent=1))
    stats.sort_stats("cumulative").print_stats(25)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(figures, indent=2) + "\n")
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
