"""How fast the simulator runs on this machine, and how evenly its state leaves it.

In one process (one core):

- ``physics_rtf``: sim seconds per wall second, physics alone (free base, standing);
- ``publish_rtf``: the service loop without rendering (200 Hz joint states, wrist wrenches and
  clock, 50 Hz tf/odom/truth, 10 Hz grasp, 15 Hz sim/state), serialised onto an in-memory bus;
- ``camera_fps``: head camera frames per wall second at 640x480 (``surrogate camera``'s work:
  render RGB + depth from a state, serialise both images and the calibration);
- ``full_rtf``: the loop plus rendering every frame in the same thread (what one process doing
  both would reach; the camera now has a process of its own).

On the wire (real router, every part its own process):

- ``joint_state_gap_ms_p50/p99/max``: wall-clock gaps between consecutive joint states at a
  subscriber, the sim at ``--rtf 1`` with the camera on (``surrogate camera`` rendering at 15 Hz,
  noise on), as the 65 ms figure before the camera left the loop was measured;
  ``with_controller``: the same with a 200 Hz stand-in controller answering every state;
- ``command_applied_next_tick``: the fraction of that controller's commands the sim applied at
  the physics step right after the state they answer (end to end: sim → router → controller →
  router → sim within one 2.5 ms step), with ``command_lag_steps`` the whole histogram, and
  ``command_applied_first_step_after_arrival`` the fraction applied at the first step after they
  reached the sim's session (what the sim's own loop adds: with the camera rendering in it, a
  command waited up to 65 ms);
- ``stalled_camera_subscriber``: the same with one more subscriber to the camera keys that is
  stopped (SIGSTOP) for the whole run: joint-state rate and gap p99 against the run without;
- ``late_tick_breakdown``: the sim's own record of that controller run (``surrogate sim
  --tick-timing-out``): per state period how late the loop woke against its deadline and how much
  of it was run-queue wait (runnable, another process on the CPU), drain, physics and publish time,
  for the periods whose joint states left late (gap above 7.5 ms) against the median period;
- ``baseline`` (with ``--baseline``): the same real-time runs, right after these, under the
  scheduling before this change (the camera at niceness 5 under the normal policy, no answer
  window): a same-run comparison;
- ``lockstep_rtf``: sim seconds per wall second of ``sim --lockstep --rtf 0`` with four stand-in
  200 Hz controllers answering every tick (camera off), and ``lockstep_rtf_camera`` with the
  camera as a fifth participant.

    python benchmarks/sim_rate.py [--seconds 5] [--wire-seconds 10] [--baseline] [--wire-only] [--json PATH]
"""

from __future__ import annotations

import argparse
import os
import shlex
import statistics
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _bus_harness import RESULTS, write_json
from _sim_wire import BASELINE_CAMERA_ARGS, BASELINE_SIM_ARGS, lockstep_run, real_time_run

DEFAULT_JSON = RESULTS / "sim_rate.json"


# -- one process ------------------------------------------------------------------------------------
def physics_rtf(seconds: float) -> float:
    from services.sim.physics import Simulation

    sim = Simulation()
    n = round(seconds / sim.timestep_s)
    t0 = time.perf_counter()
    sim.step(n)
    return sim.time_s / (time.perf_counter() - t0)


def loop_rtf(seconds: float, render: bool) -> float:
    from services.camera.main import CameraConfig, CameraNode
    from services.memory_bus import MemoryBus, MemoryNetwork
    from services.sim.config import SimConfig
    from services.sim.node import SimNode

    network = MemoryNetwork()
    node = SimNode(MemoryBus(network, role="evaluator"), SimConfig(rtf=0.0))
    camera = CameraNode(MemoryBus(network), CameraConfig()) if render else None
    node.publish_due()
    if camera is not None:
        camera.step()  # the first frame uploads textures: not part of the rate
    n = round(seconds / node.sim.timestep_s)
    t0 = time.perf_counter()
    for _ in range(n):
        node.tick()
        if camera is not None:
            camera.step()
        network.log.clear()
    rate = node.sim.time_s / (time.perf_counter() - t0)
    node.close()
    if camera is not None:
        camera.close()
    return rate


def camera_fps(frames: int) -> float:
    from services.camera.main import CameraConfig, CameraNode
    from services.memory_bus import MemoryBus, MemoryNetwork
    from services.sim.config import SimConfig
    from services.sim.node import SimNode

    network = MemoryNetwork()
    node = SimNode(MemoryBus(network, role="evaluator"), SimConfig(rtf=0.0))
    camera = CameraNode(MemoryBus(network), CameraConfig())
    node.publish_due()
    camera.step()
    elapsed = 0.0
    for _ in range(frames):
        while not node.tick() or node.sim.time_ns % node.render_period_ns >= node.state_period_ns:
            pass  # to the next sim/state
        t0 = time.perf_counter()
        assert camera.step()
        elapsed += time.perf_counter() - t0
        network.log.clear()
    node.close()
    camera.close()
    return frames / elapsed


GAP_KEYS = ("joint_state_gap_ms_p50", "joint_state_gap_ms_p99", "joint_state_gap_ms_max", "joint_state_rate_hz")
COMMAND_KEYS = ("command_applied_next_tick", "command_applied_first_step_after_arrival", "command_lag_steps")


def in_process(args: argparse.Namespace) -> tuple[dict[str, float], dict[str, list[float]]]:
    runs: dict[str, list[float]] = {"physics_rtf": [], "publish_rtf": [], "camera_fps": [], "full_rtf": []}
    for i in range(args.repeats):
        print(f"in-process figures, run {i + 1}/{args.repeats} ...", flush=True)
        runs["physics_rtf"].append(physics_rtf(args.seconds))
        runs["publish_rtf"].append(loop_rtf(args.seconds, render=False))
        runs["camera_fps"].append(camera_fps(args.frames))
        runs["full_rtf"].append(loop_rtf(min(args.seconds, 2.0), render=True))
    return {k: round(statistics.median(v), 3) for k, v in runs.items()}, runs


def real_time_figures(args: argparse.Namespace, tmp: Path, baseline: bool) -> dict[str, object]:
    """The real-time runs (without and with a controller); ``baseline``: the old scheduling."""
    sim_args, camera_args = (
        (BASELINE_SIM_ARGS, BASELINE_CAMERA_ARGS) if baseline else (tuple(shlex.split(args.sim_args)), ())
    )
    label = "baseline scheduling" if baseline else "sim at rtf 1 with the camera"
    print(f"on the wire, {label}, {args.wire_seconds:g} s ...", flush=True)
    gaps = real_time_run(args.wire_seconds, False, tmp, False, sim_args, camera_args)
    print("... and with a 200 Hz controller answering every state", flush=True)
    wire = real_time_run(args.wire_seconds, False, tmp, True, sim_args, camera_args)
    return {
        **{k: gaps[k] for k in GAP_KEYS},
        **{k: wire[k] for k in COMMAND_KEYS},
        "with_controller": {k: wire[k] for k in GAP_KEYS},
        "late_tick_breakdown": wire["sim_side"],
        "late_tick_breakdown_without_controller": gaps["sim_side"],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=5.0, help="sim seconds per in-process measurement")
    parser.add_argument("--repeats", type=int, default=3, help="repeats of the in-process figures; medians reported")
    parser.add_argument("--frames", type=int, default=30, help="camera frames per measurement")
    parser.add_argument("--wire-seconds", type=float, default=10.0, help="seconds of the on-the-wire runs")
    parser.add_argument("--baseline", action="store_true", help="also the real-time runs under the old scheduling")
    parser.add_argument("--wire-only", action="store_true", help="only the real-time runs (development)")
    parser.add_argument(
        "--sim-args", default="", help="more flags for the sim of the real-time runs (not the baseline)"
    )
    parser.add_argument("--json", type=Path, default=DEFAULT_JSON, help=f"where to write the figures ({DEFAULT_JSON})")
    args = parser.parse_args(argv)
    medians, runs = ({}, {}) if args.wire_only else in_process(args)
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        real_time = real_time_figures(args, tmp, baseline=False)
        baseline = real_time_figures(args, tmp, baseline=True) if args.baseline else None
        if not args.wire_only:
            print("... again with a stopped subscriber on the camera keys", flush=True)
            stalled = real_time_run(args.wire_seconds, stall=True, tmp=tmp)
            print("lockstep: sim + four 200 Hz stand-in controllers, as fast as they go ...", flush=True)
            lock = lockstep_run(args.seconds, camera=False, tmp=tmp)
            print("... and with the camera as a fifth participant", flush=True)
            lock_camera = lockstep_run(args.seconds, camera=True, tmp=tmp)
    figures: dict[str, object] = {**medians, **real_time, "sim_args": args.sim_args}
    if baseline is not None:
        figures["baseline"] = baseline
    if not args.wire_only:
        with_controller = real_time["with_controller"]
        assert isinstance(with_controller, dict)
        figures |= {
            "lockstep_rtf": round(float(lock["real_time_factor"]), 3),  # type: ignore[arg-type]
            "lockstep_rtf_camera": round(float(lock_camera["real_time_factor"]), 3),  # type: ignore[arg-type]
            "lockstep_timeouts": {"controllers": lock["lockstep"], "with_camera": lock_camera["lockstep"]},
            "stalled_camera_subscriber": {
                **{k: v for k, v in stalled.items() if k not in ("samples", "sim_side")},
                "rate_ratio": round(stalled["joint_state_rate_hz"] / with_controller["joint_state_rate_hz"], 3),  # type: ignore[operator]
                "gap_p99_ratio": round(
                    stalled["joint_state_gap_ms_p99"] / with_controller["joint_state_gap_ms_p99"], 3
                ),  # type: ignore[operator]
            },
            "runs": {k: [round(x, 3) for x in v] for k, v in runs.items()},
        }
    figures["targets"] = {"joint_state_gap_ms_p99": 7.5, "command_applied_next_tick": 0.99, "stalled_ratio_within": 0.1}
    figures["load_average_at_end"] = round(os.getloadavg()[0], 1)
    figures["machine_note"] = (
        "2 shared cores, Mesa software rendering (EGL); in-process figures are medians of the runs"
    )
    print_table(figures)
    write_json(figures, args.json)
    return 0


def print_table(figures: dict[str, object]) -> None:
    print(f"\n{'figure':<34}{'value':>10}{'baseline':>10}{'target':>10}")
    base = figures.get("baseline")
    for key in ("physics_rtf", "publish_rtf", "camera_fps", "full_rtf"):
        if key in figures:
            print(f"{key:<34}{figures[key]!s:>10}")
    for key, target in (("joint_state_gap_ms_p50", ""), ("joint_state_gap_ms_p99", "<= 7.5"),
                        ("joint_state_gap_ms_max", ""), ("joint_state_rate_hz", ""),
                        ("command_applied_next_tick", ">= 0.99"),
                        ("command_applied_first_step_after_arrival", "")):  # fmt: skip
        old = base[key] if isinstance(base, dict) else ""
        print(f"{key:<34}{figures[key]!s:>10}{old!s:>10}{target:>10}")
    wire = figures["with_controller"]
    assert isinstance(wire, dict)
    for key in GAP_KEYS[:3]:
        old = base["with_controller"][key] if isinstance(base, dict) else ""
        print(f"{key + ' (+ctrl)':<34}{wire[key]!s:>10}{old!s:>10}")
    late = figures["late_tick_breakdown"]
    if isinstance(late, dict) and late.get("late_period_mean"):
        print(f"sim side (+ctrl): gap p99 {late['state_gap_ms_p99']} ms, {late['late_periods']} late periods; "
              f"in them on average: {late['late_period_mean']}")  # fmt: skip
    stall = figures.get("stalled_camera_subscriber")
    if isinstance(stall, dict):
        print(f"{'stalled: rate ratio':<34}{stall['rate_ratio']:>10}{'':>10}{'0.9-1.1':>10}")
        print(f"{'stalled: gap p99 ratio':<34}{stall['gap_p99_ratio']:>10}{'':>10}{'<= 1.1':>10}")
    for key in ("lockstep_rtf", "lockstep_rtf_camera"):
        if key in figures:
            print(f"{key:<34}{figures[key]!s:>10}")


if __name__ == "__main__":
    raise SystemExit(main())
