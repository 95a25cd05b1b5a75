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
import time
from pathlib import Path
from typing import Any

sys.path[:0] = [str(Path(__file__).resolve().parents[1]), str(Path(__file__).resolve().parents[1] / "tests")]

import lsl_loopback  # noqa: E402,F401  (LSLAPICFG for every LSL process started here)
from _bus_harness import REPO, RESULTS, child_env, router, surrogate, table  # noqa: E402
from cue_block_run import CueBlock, record_cue_block  # noqa: E402

from services.config import BusConfig  # noqa: E402
from services.experiments.seeds import parse_seeds  # noqa: E402
from services.ssvep.online import OnlineDecoderConfig  # noqa: E402

PATHS = ("in-process", "wire", "lsl")
TRIALS_PER_CLASS = 6
WINDOW_S = OnlineDecoderConfig().window_s  # what the hybrid classifies (as the experiment's own calibration)


def record_block(seed: int, endpoint: str, run_dir: Path, via_lsl: bool, pace: float) -> Path:
    """One cued block of subject ``seed`` over the wire (``tests/cue_block_run.py``), recorded;
    returns the recording."""
    recording = run_dir / f"block_{'lsl' if via_lsl else 'wire'}_{seed}.mcap"
    block = CueBlock(seed, seed, TRIALS_PER_CLASS, via_lsl=via_lsl, pace=pace, end_timeout_s=60 + 3 * 200 / pace)
    config = BusConfig(connect=(endpoint,), role="evaluator")
    return record_cue_block(block, config, child_env(endpoint), run_dir, recording).recording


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
