"""Closed-loop figures of a ``tdca+fbcca`` model calibrated three ways, per online subject seed:

- ``in-process``: today's ``surrogate ssvep calibrate --subject-seed S`` (the block synthesised inside);
- ``wire``: a cued block over the wire (``cue-block`` -> ``cue-follower``, the synthesizer on the bus,
  ``surrogate record``), fitted with ``surrogate ssvep calibrate --from FILE.mcap``;
- ``lsl``: the same block with the EEG through LSL: the synthesizer in another namespace, streamed
  out by ``surrogate lsl-out`` and in again by ``surrogate eeg --source lsl`` (an amplifier's path).

Every block has the in-process block's session seed (S + 7,000,000) and size (6 cues per stimulus)
and is fitted with the hybrid's window. Each model then runs ``surrogate experiment bci --online-only
--online-seed S --online-decoder tdca+fbcca --online-ssvep-args "--model X.npz"`` (lockstep, sim
time: the machine's load changes the duration, not the figures). LSL runs on loopback only
(``tests/lsl_loopback.py``'s ``lsl_api.cfg``).

    python benchmarks/calibration_paths.py [--seeds 1000-1002] [--paths in-process,wire,lsl]

Prints a table and writes ``benchmarks/results/calibration_paths.json`` (after every session, so a
stopped run keeps what it measured)."""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path[:0] = [str(Path(__file__).resolve().parents[1]), str(Path(__file__).resolve().parents[1] / "tests")]

import lsl_loopback  # noqa: E402,F401  (LSLAPICFG for every LSL process started here)
from _bus_harness import REPO, RESULTS, child_env, router, surrogate, table  # noqa: E402

from schemas.base import Message  # noqa: E402
from schemas.bci import CalibrationCue  # noqa: E402
from schemas.registry import topic  # noqa: E402
from schemas.robot import Clock  # noqa: E402
from services.bus import open_bus  # noqa: E402
from services.config import BusConfig  # noqa: E402
from services.experiments.seeds import parse_seeds  # noqa: E402
from services.ssvep.calibration import CALIBRATION_SESSION_OFFSET  # noqa: E402
from services.ssvep.online import OnlineDecoderConfig  # noqa: E402
from services.subscription import Received  # noqa: E402

PATHS = ("in-process", "wire", "lsl")
AMP = "amp"  # the namespace of the "amplifier" (synthesizer + lsl-out) on the LSL path
TRIALS_PER_CLASS = 6
N_CLASSES = 4
WINDOW_S = OnlineDecoderConfig().window_s  # what the hybrid classifies (as the experiment's own calibration)


def relay_to(pub: Any) -> Callable[[Received[Message]], None]:
    def relay(item: Received[Message]) -> None:
        pub.publish(item.message)

    return relay


def record_block(seed: int, endpoint: str, run_dir: Path, via_lsl: bool, pace: float) -> Path:
    """One cued block of subject ``seed`` over the wire, recorded; returns the recording."""
    recording = run_dir / f"block_{'lsl' if via_lsl else 'wire'}_{seed}.mcap"
    synth = ["eeg", "--subject-seed", str(seed), "--session-seed", str(seed + CALIBRATION_SESSION_OFFSET)]
    main = {
        "recorder": ["record", "--out", str(recording)],
        "ui": ["cue-block", "--seed", str(seed), "--trials-per-class", str(TRIALS_PER_CLASS)],
        "user": ["cue-follower", "--seed", str(seed)],
        "eeg": ["eeg", "--source", "lsl", "--stream", f"{AMP}-eeg"] if via_lsl else synth,
    }
    amp = {"lsl_out": ["lsl-out", "--name-prefix", AMP], "eeg": synth} if via_lsl else {}
    env = child_env(endpoint)
    procs: list[subprocess.Popen[bytes]] = []
    logs = []

    def start(name: str, args: list[str], namespace: str = "") -> None:
        log = (run_dir / f"{recording.stem}_{namespace or 'main'}_{name}.log").open("w")
        logs.append(log)
        extra = ["--namespace", namespace] if namespace else []
        procs.append(
            subprocess.Popen(surrogate(*args, *extra), cwd=REPO, env=env, stdout=log, stderr=subprocess.STDOUT)
        )

    config = BusConfig(connect=(endpoint,), role="evaluator")
    bus = open_bus(config)
    amp_bus = open_bus(config.model_copy(update={"namespace": AMP})) if via_lsl else None
    cues: list[CalibrationCue] = []

    def keep_cue(item: Received[Message]) -> None:
        if isinstance(item.message, CalibrationCue):
            cues.append(item.message)

    subs = [bus.subscribe("ui/cue", callback=keep_cue)]
    clocks = [bus.publisher("sim/clock")]
    if amp_bus is not None:  # the amplifier's synthesizer sees what the user sees: relay stimuli, attention
        for key in (topic("ui/stimuli").name, topic("user/attention").name):
            subs.append(bus.subscribe(key, callback=relay_to(amp_bus.publisher(key))))
        clocks.append(amp_bus.publisher("sim/clock"))
    stop = threading.Event()

    def run_clock() -> None:
        now = 1_000_000_000
        while not stop.is_set():
            now += 10_000_000
            for pub in clocks:
                pub.publish(Clock(header=pub.header(now), real_time_factor=pace))
            time.sleep(0.01 / pace)

    clock_thread = threading.Thread(target=run_clock, daemon=True)

    def wait_alive(on_bus, names: set[str], tick=None) -> None:  # type: ignore[no-untyped-def]
        deadline = time.monotonic() + 90
        while not names <= on_bus.alive_services():
            if any(p.poll() is not None for p in procs) or time.monotonic() > deadline:
                raise RuntimeError(f"{names - on_bus.alive_services()} did not come up (logs in {run_dir})")
            if tick is not None:  # lsl-out creates its streams once the sim clock runs
                tick.publish(Clock(header=tick.header(1_000_000_000), real_time_factor=pace))
            time.sleep(0.2)

    n_trials = N_CLASSES * TRIALS_PER_CLASS
    try:
        for name, args in amp.items():
            start(name, args, AMP)
        if amp_bus is not None:
            wait_alive(amp_bus, set(amp), clocks[1])
        for name, args in main.items():
            start(name, args)
        wait_alive(bus, set(main))
        time.sleep(1.0)  # the recorder's subscriptions
        clock_thread.start()
        deadline = time.monotonic() + 60 + 3 * 200 / pace
        while not any(c.trial == n_trials for c in cues):
            if time.monotonic() > deadline or any(p.poll() is not None for p in procs):
                raise RuntimeError(f"the block did not end ({len(cues)} cues; logs in {run_dir})")
            time.sleep(0.5)
        time.sleep(0.5)
    finally:
        stop.set()
        if clock_thread.is_alive():  # no publishing while the bus closes
            clock_thread.join(timeout=5)
        for sub in subs:
            sub.close()
        bus.close()
        if amp_bus is not None:
            amp_bus.close()
        for proc in reversed(procs):  # the recorder last
            proc.terminate()
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
        for log in logs:
            log.close()
    return recording


def calibrate(seed: int, path: str, run_dir: Path, pace: float) -> tuple[Path, str]:
    """The model of one calibration path; returns it and the fit's report line."""
    model = run_dir / f"tdca_{path}_{seed}.npz"
    source = ["--subject-seed", str(seed)]
    if path != "in-process":
        with router() as endpoint:  # a router of the block's own
            source = ["--from", str(record_block(seed, endpoint, run_dir, path == "lsl", pace))]
    args = ["ssvep", "calibrate", *source, "--method", "tdca", "--window-s", str(WINDOW_S), "--out", str(model)]
    done = subprocess.run(surrogate(*args), cwd=REPO, capture_output=True, text=True, timeout=600)
    if done.returncode != 0:
        raise RuntimeError(f"calibrate {path} seed {seed} failed:\n{done.stdout}{done.stderr}")
    return model, done.stdout.strip().splitlines()[-1] if done.stdout.strip() else ""


def closed_loop(seed: int, model: Path, run_dir: Path) -> dict[str, object]:
    out = run_dir / f"bci_{model.stem}"
    args = [
        "experiment", "bci", "--online-only", "--online-seed", str(seed), "--online-decoder", "tdca+fbcca",
        "--online-ssvep-args", f"--model {model}", "--out", str(out), "--json", str(out / "bci.json"),
    ]  # fmt: skip
    log = run_dir / f"bci_{model.stem}.log"
    with log.open("w") as f:
        done = subprocess.run(surrogate(*args), cwd=REPO, stdout=f, stderr=subprocess.STDOUT)
    if done.returncode != 0:
        raise RuntimeError(f"closed loop of {model.name} failed (exit {done.returncode}; log {log})")
    online = json.loads((out / "bci.json").read_text())["online"]
    keys = ("n_commands", "n_recognised_within", "recognised_within_2_5s", "n_false_activations",
            "false_activations_per_min", "rest_minutes", "n_wrong", "n_intents_during_commands",
            "wrong_command_rate", "median_delay_s", "wall_s")  # fmt: skip
    session = online["sessions"][0] if online.get("sessions") else online
    return {k: online.get(k, session.get(k)) for k in keys}


def row(seed: int | str, path: str, f: dict[str, object]) -> list[str]:
    delay = f["median_delay_s"]
    return [
        str(seed),
        path,
        f"{100 * float(f['recognised_within_2_5s']):.1f} % ({f['n_recognised_within']}/{f['n_commands']})",  # type: ignore[arg-type]
        f"{float(f['false_activations_per_min']):.2f} ({f['n_false_activations']})",  # type: ignore[arg-type]
        f"{100 * float(f['wrong_command_rate']):.1f} % ({f['n_wrong']}/{f['n_intents_during_commands']})",  # type: ignore[arg-type]
        "-" if delay is None else f"{float(delay):.2f} s",  # type: ignore[arg-type]
    ]


def pooled(results: list[dict[str, Any]], path: str) -> dict[str, Any]:
    """One path's sessions pooled over commands and rest (as ``experiment bci --online-seeds``)."""
    mine = [r for r in results if r["calibration"] == path]
    total = {k: sum(int(r[k]) for r in mine) for k in COUNTS}
    rest = sum(float(r["rest_minutes"]) for r in mine)
    delays = sorted(float(r["median_delay_s"]) for r in mine if r["median_delay_s"] is not None)
    return {
        **total,
        "rest_minutes": rest,
        "recognised_within_2_5s": total["n_recognised_within"] / max(total["n_commands"], 1),
        "false_activations_per_min": total["n_false_activations"] / rest if rest else 0.0,
        "wrong_command_rate": total["n_wrong"] / max(total["n_intents_during_commands"], 1),
        "median_delay_s": statistics.median(delays) if delays else None,  # median of the sessions' medians
        "seeds": [r["seed"] for r in mine],
    }


COUNTS = ("n_commands", "n_recognised_within", "n_false_activations", "n_wrong", "n_intents_during_commands")
HEADER = ["seed", "calibration", "within 2.5 s", "false act./min", "wrong", "median delay"]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    parser.add_argument("--seeds", default="1000-1002", help="online subject seeds (default 1000-1002)")
    parser.add_argument("--paths", default=",".join(PATHS), help=f"calibration paths, of {', '.join(PATHS)}")
    parser.add_argument("--pace", type=float, default=6.0, help="sim s per wall s of the blocks' clock (default 6)")
    parser.add_argument("--work-dir", default="", help="where blocks, models and logs go (default: a temp dir)")
    parser.add_argument("--json", default=str(RESULTS / "calibration_paths.json"), help="where to write the figures")
    args = parser.parse_args(argv)
    try:
        seeds = parse_seeds(args.seeds)
    except ValueError as exc:
        parser.error(str(exc))
    paths = [p.strip() for p in args.paths.split(",") if p.strip()]
    if unknown := [p for p in paths if p not in PATHS]:
        parser.error(f"--paths: {', '.join(unknown)} not one of {', '.join(PATHS)}")
    if args.pace <= 0:
        parser.error("--pace must be > 0")
    run_dir = Path(args.work_dir) if args.work_dir else Path(tempfile.mkdtemp(prefix="calibration_paths_"))
    run_dir.mkdir(parents=True, exist_ok=True)
    os.environ.setdefault("SURROGATE_LOG", "WARNING")
    print(f"seeds {seeds}, paths {paths}, window {WINDOW_S} s, work dir {run_dir}", flush=True)
    results: list[dict[str, Any]] = []
    rows: list[list[str]] = []
    for seed in seeds:
        for path in paths:
            started = time.monotonic()
            print(f"seed {seed}, {path}: calibrating ...", flush=True)
            model, fit_line = calibrate(seed, path, run_dir, args.pace)
            print(f"  {fit_line}\n  closed loop ...", flush=True)
            figures = closed_loop(seed, model, run_dir)
            results.append({"seed": seed, "calibration": path, "fit": fit_line, **figures})
            rows.append(row(seed, path, figures))
            print(f"  {' | '.join(rows[-1][2:])}  ({time.monotonic() - started:.0f} s)", flush=True)
            out = {"window_s": WINDOW_S, "trials_per_class": TRIALS_PER_CLASS, "results": results}
            Path(args.json).parent.mkdir(parents=True, exist_ok=True)
            Path(args.json).write_text(json.dumps(out, indent=2) + "\n")
    pools = {path: pooled(results, path) for path in paths}
    rows += [row("pooled", path, figures) for path, figures in pools.items()]
    out = {"window_s": WINDOW_S, "trials_per_class": TRIALS_PER_CLASS, "results": results, "pooled": pools}
    Path(args.json).write_text(json.dumps(out, indent=2) + "\n")
    print("\n" + table(rows, HEADER))
    print(f"\nwrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
