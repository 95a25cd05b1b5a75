"""The closed-loop part of ``surrogate experiment vision``: the robot on its planar base, driven
along a path of turns and walks, with the sim, camera and vision services in lockstep; SLAM
drift and the object memory scored against the sim's ground truth from the recording.

The robot starts 1.2 m in front of the seated user's HMD marker, looking at it (3 s), then turns
away and walks a 3 m path of four legs and four quarter turns (:data:`MOVES`); the marker leaves
the view on the first turn and comes back only at the end, so the memory is scored after 20 s
out of view and the re-sighting shows how far the map drifted from the marker.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from schemas.registry import topic
from services.experiments.base_path import segments_for, total_duration_s, walked_m
from services.experiments.harness import RunContext, RunSpec, read_recording, run_stack, service
from services.vision.frame_inputs import pose_matrix
from services.vision.slam import se3

QUARTER = math.pi / 2
MOVES = [("hold", 3.0), ("turn", -QUARTER), ("walk", 0.4), ("turn", -QUARTER), ("walk", 1.2), ("turn", -QUARTER)]
MOVES += [("walk", 0.8), ("turn", -QUARTER), ("walk", 0.6), ("hold", 1.0)]
"""3.0 m of walking and four right quarter turns through the free floor between the desk
(x ≤ 1.45 m), the seated partner and the round table (x ≥ 3.28 m, y ≤ 0 m) and the user
(y ≥ 1.74 m): world (2.3, 0.68) → (2.7, 0.68) → (2.7, −0.52) → (1.9, −0.52) → (1.9, 0.08),
ending turned towards the user again, 1.9 m from the marker."""
START = (2.3, 0.676, math.pi / 2)
"""Base start ``(x [m], y [m], yaw [rad])`` in the world: 1.2 m from the HMD marker, facing it
(the marker site at (2.3, 1.93, 1.17), its normal along −y; computed with
``services.vision.marker_views``)."""
MEMORY_AFTER_S = 20.0
MEMORY_OBJECT = "marker_7"


@dataclass(frozen=True)
class ClosedLoopResult:
    figures: dict[str, Any]
    series: dict[str, np.ndarray]


def build_spec(args: argparse.Namespace, out_dir: Path) -> RunSpec:
    speed, turn = args.speed_mps, args.turn_radps
    moves = ", ".join(f"{kind} {amount:.4f}" for kind, amount in MOVES)
    participants = "camera,vision,base_path"
    x, y, yaw = START
    sim = service(
        "surrogate", "sim", "--base-mode", "planar", "--robot-x", str(x), "--robot-y", str(y),
        "--robot-yaw", str(yaw), "--lockstep", "--lockstep-wait-for", participants, "--rtf", str(args.rtf),
        depends_on=("router", "recorder", "camera", "vision", "base_path"),
    )  # fmt: skip
    return RunSpec(
        name="vision_slam",
        out_dir=out_dir,
        services={
            "camera": service("surrogate", "camera", "--noise-seed", str(args.seed)),
            "vision": service("surrogate", "vision", "--detectors", "marker", ready_timeout_s=120.0),
            "base_path": service(
                "python",
                "-m",
                "services.experiments.base_path_driver",
                "--moves",
                moves,
                "--speed-mps",
                str(speed),
                "--turn-radps",
                str(turn),
            ),
            "sim": sim,
        },
        wall_timeout_s=args.wall_timeout_s,
    )


def path_duration_s(args: argparse.Namespace) -> float:
    return total_duration_s(segments_for(MOVES, args.speed_mps, args.turn_radps))


def run_closed_loop(args: argparse.Namespace, out_dir: Path) -> ClosedLoopResult:
    spec = build_spec(args, out_dir)
    end_s = path_duration_s(args) + 1.0

    def done(ctx: RunContext) -> bool:
        return ctx.clock.now_s() >= end_s

    def progress(ctx: RunContext) -> str:
        return f"path {min(ctx.clock.now_s() / end_s, 1.0) * 100:.0f} %"

    outcome = run_stack(spec, done, progress)
    result = score_recording(outcome.recording, walked_m(segments_for(MOVES, args.speed_mps, args.turn_radps)))
    result.figures["wall_s"] = round(outcome.wall_s, 1)
    result.figures["real_time_factor"] = round(outcome.real_time_factor, 3)
    result.figures["recording"] = str(outcome.recording)
    return result


def _interpolated(stamps: np.ndarray, positions: np.ndarray, t: int) -> np.ndarray:
    return np.array([np.interp(t, stamps, positions[:, i]) for i in range(3)])


TRUTH = topic("truth/{entity}").name
CAMERA_POSE = topic("vision/camera_pose").name
MEMORY = topic("vision/objects").name
"""The topics scored (looked up in the registry, so a misspelt one fails at import)."""


def score_recording(path: Path, commanded_m: float) -> ClosedLoopResult:
    """SLAM drift and the memory's error from a recording of the closed loop."""
    truth: dict[str, list[tuple[int, np.ndarray]]] = {"camera": [], "base": [], "marker": []}
    camera_poses: list[tuple[int, np.ndarray]] = []
    memories: list[tuple[int, Any]] = []
    for item in read_recording(path, {TRUTH, CAMERA_POSE, MEMORY}):
        message: Any = item.message
        stamp = message.header.stamp_ns
        if item.topic == TRUTH and item.param in truth:
            truth[str(item.param)].append((stamp, pose_matrix(message.pose)))
        elif item.topic == CAMERA_POSE:
            camera_poses.append((stamp, pose_matrix(message.pose)))
        elif item.topic == MEMORY:
            memories.append((stamp, message))
    if not camera_poses or not truth["base"] or not truth["camera"]:
        raise ValueError(
            f"{path}: the recording has {len(camera_poses)} vision/camera_pose and {len(truth['camera'])} "
            "truth/camera messages; expected both (did vision and the sim run?)"
        )
    world_from_map = sorted(truth["base"], key=lambda s: s[0])[0][1]  # map = odom = the base's start pose
    map_from_world = se3.inverse(world_from_map)
    cam = sorted(truth["camera"], key=lambda s: s[0])
    cam_stamps = np.array([s for s, _ in cam])
    cam_positions = np.array([(map_from_world @ p)[:3, 3] for _, p in cam])
    base = sorted(truth["base"], key=lambda s: s[0])
    base_xy = np.array([p[:2, 3] for _, p in base])
    travelled = float(np.sum(np.linalg.norm(np.diff(base_xy, axis=0), axis=1)))
    camera_poses.sort(key=lambda s: s[0])
    stamps = np.array([s for s, _ in camera_poses])
    estimated = np.array([p[:3, 3] for _, p in camera_poses])
    true_positions = np.array([_interpolated(cam_stamps, cam_positions, int(s)) for s in stamps])
    errors = np.linalg.norm(estimated - true_positions, axis=1)
    figures: dict[str, Any] = {
        "slam": {
            "drift_pct": round(100 * float(errors[-1]) / max(travelled, 1e-9), 3),
            "final_error_mm": round(1000 * float(errors[-1]), 2),
            "max_error_mm": round(1000 * float(errors.max()), 2),
            "travelled_m": round(travelled, 3),
            "commanded_m": round(commanded_m, 3),
            "frames": len(camera_poses),
            "odometry": "the sim's planar odometry is exact (its encoders); see slam_corrupted_odometry",
        }
    }
    figures["memory"] = _memory_figures(memories, truth["marker"], map_from_world)
    series = {
        "t_s": stamps * 1e-9,
        "estimated_xy": estimated[:, :2],
        "truth_xy": true_positions[:, :2],
        "error_mm": 1000 * errors,
    }
    return ClosedLoopResult(figures, series)


def _memory_figures(
    memories: list[tuple[int, Any]], marker_truth: list[tuple[int, np.ndarray]], map_from_world: np.ndarray
) -> dict[str, Any]:
    if not marker_truth:
        return {"available": False, "reason": "no truth/marker in the recording"}
    truth_map = (map_from_world @ marker_truth[-1][1])[:3, 3]  # the user sits still
    seen = [(stamp, obj) for stamp, message in memories for obj in message.objects if obj.object_id == MEMORY_OBJECT]
    if not seen:
        return {"available": False, "reason": f"{MEMORY_OBJECT} was never memorised"}
    # the first message in which the object has been out of view for MEMORY_AFTER_S
    later = [(stamp, obj) for stamp, obj in seen if stamp - obj.last_seen.to_ns() >= MEMORY_AFTER_S * 1e9]
    if not later:
        longest = max((stamp - obj.last_seen.to_ns()) * 1e-9 for stamp, obj in seen)
        return {
            "available": False,
            "reason": f"{MEMORY_OBJECT} out of view for {longest:.1f} s at most (< {MEMORY_AFTER_S} s)",
        }
    stamp, obj = later[0]
    last_seen = obj.last_seen.to_ns()
    position = np.array(obj.pose.position.to_list())
    longest_stamp, longest_obj = max(seen, key=lambda s: s[0] - s[1].last_seen.to_ns())
    _, final_obj = seen[-1]
    final_position = np.array(final_obj.pose.position.to_list())
    return {
        "error_mm": round(1000 * float(np.linalg.norm(position - truth_map)), 2),
        "after_out_of_view_s": round((stamp - last_seen) * 1e-9, 2),
        "longest_out_of_view_s": round((longest_stamp - longest_obj.last_seen.to_ns()) * 1e-9, 2),
        "final_error_mm": round(1000 * float(np.linalg.norm(final_position - truth_map)), 2),
        "final_in_view": bool(final_obj.in_view),
        "object": MEMORY_OBJECT,
        "sigma_mm": round(1000 * math.sqrt(sum(obj.covariance[i * 7] for i in range(3))), 2),
        "sightings": obj.sightings,
    }


def plot_closed_loop(result: ClosedLoopResult, out_dir: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = result.series
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4.2))
    left.plot(s["truth_xy"][:, 0], s["truth_xy"][:, 1], "k-", label="truth")
    left.plot(s["estimated_xy"][:, 0], s["estimated_xy"][:, 1], "C1--", label="SLAM")
    left.set_aspect("equal")
    left.set_xlabel("map x [m]")
    left.set_ylabel("map y [m]")
    left.set_title("head camera path in the map")
    left.legend()
    right.plot(s["t_s"], s["error_mm"])
    right.set_xlabel("sim time [s]")
    right.set_ylabel("camera position error [mm]")
    right.set_title(f"drift {result.figures['slam']['drift_pct']} % of {result.figures['slam']['travelled_m']} m")
    right.grid(alpha=0.3)
    fig.tight_layout()
    path = out_dir / "vision_slam.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return [path]


def walked_m_default(args: argparse.Namespace) -> float:
    """The distance the path commands [m] (to compare with what the base travelled)."""
    return walked_m(segments_for(MOVES, args.speed_mps, args.turn_radps))
