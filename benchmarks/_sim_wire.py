"""The sim on the wire, for ``benchmarks/sim_rate.py``: a real router, every part its own process.

- :func:`real_time_run`: the sim at ``--rtf 1`` with ``surrogate camera`` rendering at 15 Hz, a
  probe subscribing to ``sim/joint_states`` (wall-clock arrival times), optionally a 200 Hz
  stand-in controller and a stopped (SIGSTOP) subscriber on the camera keys; returns the gaps, the
  command lag and the sim's own per-period timing (``surrogate sim --tick-timing-out``);
- :func:`lockstep_run`: ``sim --lockstep --rtf 0`` with four stand-in controllers (and the camera).

``BASELINE_*``: the flags that give the loop as it was before the scheduling change (the camera at
niceness 5 under the normal policy, no answer window), for a same-run comparison
(``sim_rate.py --baseline``).

    python benchmarks/_sim_wire.py --role probe|stalled ...   # the helper processes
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
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _bus_harness import REPO, child_env, router, surrogate

CONTROLLERS = ("head", "torso", "left_arm", "right_arm")
BASELINE_SIM_ARGS = ("--cpu-slice-ms", "0", "--answer-window", "0")
BASELINE_CAMERA_ARGS = ("--niceness", "5", "--no-sched-idle")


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


def real_time_run(
    seconds: float,
    stall: bool,
    tmp: Path,
    controller: bool = True,
    sim_args: tuple[str, ...] = (),
    camera_args: tuple[str, ...] = (),
) -> dict[str, object]:
    """Sim at rtf 1, camera on, a probe, and a stand-in controller (and a stopped camera subscriber)."""
    with router() as endpoint:
        env = child_env(endpoint)
        tag = f"{stall}_{controller}_{len(list(tmp.glob('arrivals_*')))}"
        stats, timing, arrivals = (tmp / f"{name}_{tag}.json" for name in ("sim_stats", "tick_timing", "arrivals"))
        me = [sys.executable, str(Path(__file__).resolve())]
        commands = {"camera": surrogate("camera", *camera_args)}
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
            sim = surrogate("sim", "--rtf", "1", "--duration-s", str(seconds + 8), "--stats-out", str(stats),
                            "--tick-timing-out", str(timing), *sim_args)  # fmt: skip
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
        "sim_side": sim_stats.get("tick_timing"),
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
    parser.add_argument("--role", choices=["probe", "stalled"], required=True)
    parser.add_argument("--out", type=Path)
    parser.add_argument("--seconds", type=float, default=10.0)
    args = parser.parse_args(argv)
    if args.role == "probe":
        probe(args.out, args.seconds)
    else:
        stalled()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
