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
- ``lockstep_rtf``: sim seconds per wall second of ``sim --lockstep --rtf 0`` with four stand-in
  200 Hz controllers answering every tick (camera off), and ``lockstep_rtf_camera`` with the
  camera as a fifth participant.

    python benchmarks/sim_rate.py [--seconds 5] [--wire-seconds 10] [--json PATH]
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _bus_harness import REPO, RESULTS, child_env, router, surrogate, write_json

DEFAULT_JSON = RESULTS / "sim_rate.json"
CONTROLLERS = ("head", "torso", "left_arm", "right_arm")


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


# -- on the wire -----------------------------------------------------------------------------------
@contextmanager
def processes(
    endpoint: str, commands: dict[str, list[str]], log_dir: Path, env: dict[str, str]
) -> Iterator[dict[str, subprocess.Popen[bytes]]]:
    procs = {}
    try:
        for name, argv in commands.items():
            with open(log_dir / f"{name}.log", "wb") as out:
                procs[name] = subprocess.Popen(argv, cwd=REPO, env=env, stdout=out, stderr=subprocess.STDOUT)
        yield procs
    finally:
        for proc in reversed(list(procs.values())):
            if proc.poll() is None:
                proc.send_signal(signal.SIGCONT)
                proc.terminate()
        for proc in procs.values():
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                proc.kill()


def probe(out: Path, seconds: float) -> None:
    """A subscriber process: wall receive times [ns] of joint states for ``seconds`` after the first."""
    import gc

    from services.bus import open_bus
    from services.config import BusConfig

    arrivals: list[int] = []
    gc.freeze()  # a measuring instrument: no full collections in the middle of the run
    with open_bus(BusConfig(connect=(os.environ["SURROGATE_CONNECT"],), wait_for_router_s=30)) as bus:
        sub = bus.subscribe("sim/joint_states", callback=lambda item: arrivals.append(item.receive_ns))
        undeclare = bus.declare_alive("bench_probe")
        deadline = time.monotonic() + 120
        while not arrivals and time.monotonic() < deadline:
            time.sleep(0.01)
        time.sleep(seconds)
        sub.close()
        undeclare()
    out.write_text(json.dumps(arrivals))


def stalled() -> None:
    """A subscriber to the camera keys; the benchmark stops it with SIGSTOP once it is up."""
    from services.bus import open_bus
    from services.config import BusConfig

    with open_bus(BusConfig(connect=(os.environ["SURROGATE_CONNECT"],), wait_for_router_s=30)) as bus:
        subs = [bus.subscribe("sim/camera/rgb"), bus.subscribe("sim/camera/depth")]
        undeclare = bus.declare_alive("bench_stalled")
        signal.sigwait([signal.SIGTERM])
        undeclare()
        for sub in subs:
            sub.close()


def wait_for_token(endpoint: str, name: str, timeout_s: float = 120.0) -> None:
    from services.bus import open_bus
    from services.config import BusConfig

    with open_bus(BusConfig(connect=(endpoint,), wait_for_router_s=30)) as bus:
        deadline = time.monotonic() + timeout_s
        while name not in bus.alive_services(timeout=0.5):
            if time.monotonic() > deadline:
                raise RuntimeError(f"{name} did not come up")


def real_time_run(seconds: float, stall: bool, tmp: Path, controller: bool = True) -> dict[str, float]:
    """Sim at rtf 1, camera on, a probe, and a stand-in controller (and a stopped camera subscriber)."""
    with router() as endpoint:
        env = child_env(endpoint)
        stats = tmp / f"sim_stats_{stall}_{controller}.json"
        arrivals = tmp / f"arrivals_{stall}_{controller}.json"
        me = [sys.executable, str(Path(__file__).resolve())]
        commands = {"camera": surrogate("camera")}
        if controller:
            commands["standin"] = [sys.executable, "-m", "services.experiments.standin_controller", "--group", "head"]
        if stall:
            commands["stalled"] = [*me, "--role", "stalled"]
        with processes(endpoint, commands, tmp, env) as procs:
            if stall:
                wait_for_token(endpoint, "bench_stalled")
                procs["stalled"].send_signal(signal.SIGSTOP)
            wait_for_token(endpoint, "camera")
            if controller:
                wait_for_token(endpoint, "standin_head")
            sim = surrogate("sim", "--rtf", "1", "--duration-s", str(seconds + 8), "--stats-out", str(stats))
            with processes(endpoint, {"sim": sim, "probe": [*me, "--role", "probe", "--out", str(arrivals),
                                                             "--seconds", str(seconds)]}, tmp, env) as inner:  # fmt: skip
                inner["probe"].wait(timeout=seconds + 180)
                inner["sim"].wait(timeout=seconds + 180)
    times = json.loads(arrivals.read_text())
    gaps = [(b - a) * 1e-6 for a, b in itertools.pairwise(times)]
    sim_stats = json.loads(stats.read_text())
    q = statistics.quantiles(gaps, n=100)
    return {
        "joint_state_gap_ms_p50": round(statistics.median(gaps), 3),
        "joint_state_gap_ms_p99": round(q[98], 3),
        "joint_state_gap_ms_max": round(max(gaps), 3),
        "joint_state_rate_hz": round(len(gaps) / ((times[-1] - times[0]) * 1e-9), 1),
        "command_applied_next_tick": round(float(sim_stats["command_applied_next_step"] or 0.0), 4),
        "command_applied_first_step_after_arrival": round(
            float(sim_stats["command_applied_first_step_after_arrival"] or 0.0), 4
        ),
        "command_lag_steps": sim_stats["command_lag_steps"],
        "joint_commands": sim_stats["joint_commands"],
        "samples": len(gaps),
    }


def lockstep_run(seconds: float, camera: bool, tmp: Path) -> dict[str, object]:
    names = [f"standin_{g}" for g in CONTROLLERS] + (["camera"] if camera else [])
    with router() as endpoint:
        env = {**child_env(endpoint), "SURROGATE_LOCKSTEP": "1"}
        stats = tmp / f"lockstep_{camera}.json"
        commands = {
            f"standin_{g}": [sys.executable, "-m", "services.experiments.standin_controller", "--group", g]
            for g in CONTROLLERS
        }
        if camera:
            commands["camera"] = surrogate("camera")
        sim = ["sim", "--lockstep", "--lockstep-wait-for", ",".join(names), "--rtf", "0"]
        sim += ["--duration-s", str(seconds), "--stats-out", str(stats)] + ([] if camera else ["--no-camera"])
        with processes(endpoint, commands, tmp, env), processes(endpoint, {"sim": surrogate(*sim)}, tmp, env) as p:
            p["sim"].wait(timeout=600)
    result: dict[str, object] = json.loads(stats.read_text())
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=5.0, help="sim seconds per in-process measurement")
    parser.add_argument("--repeats", type=int, default=3, help="repeats of the in-process figures; medians reported")
    parser.add_argument("--frames", type=int, default=30, help="camera frames per measurement")
    parser.add_argument("--wire-seconds", type=float, default=10.0, help="seconds of the on-the-wire runs")
    parser.add_argument("--json", type=Path, default=DEFAULT_JSON, help=f"where to write the figures ({DEFAULT_JSON})")
    parser.add_argument("--role", choices=["bench", "probe", "stalled"], default="bench", help=argparse.SUPPRESS)
    parser.add_argument("--out", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.role == "probe":
        probe(args.out, args.seconds)
        return 0
    if args.role == "stalled":
        stalled()
        return 0
    runs: dict[str, list[float]] = {"physics_rtf": [], "publish_rtf": [], "camera_fps": [], "full_rtf": []}
    for i in range(args.repeats):
        print(f"in-process figures, run {i + 1}/{args.repeats} ...", flush=True)
        runs["physics_rtf"].append(physics_rtf(args.seconds))
        runs["publish_rtf"].append(loop_rtf(args.seconds, render=False))
        runs["camera_fps"].append(camera_fps(args.frames))
        runs["full_rtf"].append(loop_rtf(min(args.seconds, 2.0), render=True))
    medians = {k: round(statistics.median(v), 3) for k, v in runs.items()}
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        print(f"on the wire: sim at rtf 1 with the camera, {args.wire_seconds:g} s ...", flush=True)
        gaps = real_time_run(args.wire_seconds, stall=False, tmp=tmp, controller=False)
        print("... and with a 200 Hz controller answering every state", flush=True)
        wire = real_time_run(args.wire_seconds, stall=False, tmp=tmp)
        print("... again with a stopped subscriber on the camera keys", flush=True)
        wire_stalled = real_time_run(args.wire_seconds, stall=True, tmp=tmp)
        print("lockstep: sim + four 200 Hz stand-in controllers, as fast as they go ...", flush=True)
        lock = lockstep_run(args.seconds, camera=False, tmp=tmp)
        print("... and with the camera as a fifth participant", flush=True)
        lock_camera = lockstep_run(args.seconds, camera=True, tmp=tmp)
    gap_keys = ("joint_state_gap_ms_p50", "joint_state_gap_ms_p99", "joint_state_gap_ms_max", "joint_state_rate_hz")
    figures: dict[str, object] = {
        **medians,
        **{k: gaps[k] for k in gap_keys},
        "command_applied_next_tick": wire["command_applied_next_tick"],
        "command_applied_first_step_after_arrival": wire["command_applied_first_step_after_arrival"],
        "command_lag_steps": wire["command_lag_steps"],
        "with_controller": {k: wire[k] for k in gap_keys},
        "lockstep_rtf": round(float(lock["real_time_factor"]), 3),  # type: ignore[arg-type]
        "lockstep_rtf_camera": round(float(lock_camera["real_time_factor"]), 3),  # type: ignore[arg-type]
        "lockstep_timeouts": {"controllers": lock["lockstep"], "with_camera": lock_camera["lockstep"]},
        "stalled_camera_subscriber": {
            **{k: v for k, v in wire_stalled.items() if k != "samples"},
            "rate_ratio": round(wire_stalled["joint_state_rate_hz"] / wire["joint_state_rate_hz"], 3),
            "gap_p99_ratio": round(wire_stalled["joint_state_gap_ms_p99"] / wire["joint_state_gap_ms_p99"], 3),
        },
        "targets": {"joint_state_gap_ms_p99": 7.5, "command_applied_next_tick": 0.99, "stalled_ratio_within": 0.1},
        "runs": {k: [round(x, 3) for x in v] for k, v in runs.items()},
        "machine_note": "2 shared cores, Mesa software rendering (EGL); in-process figures are medians of the runs",
    }
    print(f"\n{'figure':<28}{'value':>12}{'target':>10}")
    for key in ("physics_rtf", "publish_rtf", "camera_fps", "full_rtf"):
        print(f"{key:<28}{medians[key]:>12}")
    for key, target in (("joint_state_gap_ms_p50", ""), ("joint_state_gap_ms_p99", "<= 7.5"),
                        ("joint_state_gap_ms_max", ""), ("joint_state_rate_hz", ""),
                        ("command_applied_next_tick", ">= 0.99"),
                        ("command_applied_first_step_after_arrival", "")):  # fmt: skip
        print(f"{key:<28}{figures[key]!s:>12}{target:>10}")
    for key in gap_keys[:3]:
        print(f"{key + ' (+ctrl)':<28}{wire[key]:>12}")
    stall = figures["stalled_camera_subscriber"]
    assert isinstance(stall, dict)
    print(f"{'stalled: rate ratio':<28}{stall['rate_ratio']:>12}{'0.9-1.1':>10}")
    print(f"{'stalled: gap p99 ratio':<28}{stall['gap_p99_ratio']:>12}{'<= 1.1':>10}")
    print(f"{'lockstep_rtf':<28}{figures['lockstep_rtf']:>12}")
    print(f"{'lockstep_rtf_camera':<28}{figures['lockstep_rtf_camera']:>12}")
    write_json(figures, args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
