"""The online BCI evaluation: a scripted session in the running stack, scored from its recording.

``run_online(args) -> dict`` runs the BCI stack on the experiment harness
(:mod:`services.experiments.harness`): router, recorder, ui, eeg, ssvep and the simulated user
following ``--scenario``, every one its own OS process, with the clock source as the lockstep
master (each tick waits for ui, user, eeg and ssvep to answer it, so the session is the same on
a loaded machine). When the user has finished its script the stack stops and the session is
scored from the recording (``user/attention`` is the ground truth, ``bci/intent`` what the
decoder said): ``recognised_within_2_5s``, ``false_activations_per_min``, ``wrong_command_rate``,
counts and the median delay from gaze arrival to intent
(:mod:`services.experiments.bci_online_scoring`, counted by
:mod:`services.experiments.bci_online_metrics`; the configuration:
:mod:`services.experiments.bci_online_config`). ``rescore=PATH`` scores a recording again
without running anything. ``surrogate experiment bci`` puts the figures under ``"online"``;
standalone::

    python -m services.experiments.bci_online --rtf 1 --json benchmarks/results/bci_online.json
"""

from __future__ import annotations

import argparse
import json
import logging
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

from services.experiments.bci_online_config import DEFAULT_EEG, OnlineConfig, config_from
from services.experiments.bci_online_scoring import format_table, pooled_sessions, score_recording
from services.experiments.harness import REPO, RunContext, RunSpec, run_stack, service
from services.experiments.seeds import parse_seeds
from services.ssvep.online import CALIBRATED_DECODERS, HYBRID_DECODERS, OnlineDecoderConfig, calibration_method
from services.user.script import expected_duration_s, load_script

__all__ = ["OnlineConfig", "config_from", "format_table", "pooled_sessions", "run_online", "score_recording"]
"""The session's configuration and scoring live in their own modules; they are importable from here."""

log = logging.getLogger("surrogate.experiment.bci_online")
REPO_ROOT = REPO
PARTICIPANTS = ("ui", "eeg", "ssvep", "user")
"""Lockstep participants of the BCI stack (the clock source waits for each of them every tick)."""


# -- the session ----------------------------------------------------------------------------------
def run_online(args: object) -> dict[str, Any]:
    """Run the scripted online session(s) and return the figures (see module doc).

    With ``seeds`` (e.g. ``"1000-1002"``) one session per subject seed, one after the other; the
    figures are then pooled over every session's commands and rest (not a mean of per-session
    rates), and each session's own figures are under ``"sessions"``."""
    cfg = config_from(args)
    if cfg.rescore:
        return score_recording(cfg, Path(cfg.rescore))
    base_dir = Path(cfg.log_dir) if cfg.log_dir else Path(tempfile.mkdtemp(prefix="bci_online_"))
    if not cfg.seeds:
        return _run_session(cfg.model_copy(update={"log_dir": str(base_dir)}))
    sessions = []
    seeds = parse_seeds(cfg.seeds)
    for i, seed in enumerate(seeds):
        print(f"online session {i + 1}/{len(seeds)}: subject seed {seed} ({cfg.decoder})", flush=True)
        sessions.append(_run_session(cfg.model_copy(update={"seed": seed, "seeds": "", "log_dir": str(base_dir)})))
    return pooled_sessions(sessions)


def session_spec(cfg: OnlineConfig, run_dir: Path) -> RunSpec:
    """The stack of one session: ui, eeg, ssvep, the scripted user and the clock (lockstep master)."""
    seed = str(cfg.seed)
    seeds = ["--subject-seed", seed, "--session-seed", seed] if cfg.eeg_command == DEFAULT_EEG else []
    decoder_args = [] if cfg.decoder == "fbcca" else ["--decoder", cfg.decoder]  # fbcca: the service default
    if cfg.decoder in CALIBRATED_DECODERS:
        decoder_args += ["--model", str(calibrate_model(cfg, run_dir))]
    clock = ["python", "-m", "services.experiments.clock_source", "--rtf", str(cfg.rtf)]
    if cfg.lockstep:
        clock += ["--lockstep", "--lockstep-wait-for", ",".join(PARTICIPANTS)]
    elif cfg.rtf == 0:
        raise ValueError("rtf 0 (as fast as possible) needs lockstep")
    services = {
        "ui": service("surrogate", "ui", "--scenario", cfg.scenario, *cfg.ui_args),
        "eeg": service(*cfg.eeg_command, *seeds, *cfg.eeg_args),
        "ssvep": service(*cfg.ssvep_command, *decoder_args, *cfg.ssvep_args),
        "user": service(
            "surrogate", "user", "--scenario", cfg.scenario, "--seed", seed, "--exit-when-done", *cfg.user_args
        ),
        "clock": service(*clock, depends_on=("router", "recorder", *PARTICIPANTS)),
    }
    services["clock"] = services["clock"].model_copy(
        update={"ready": services["clock"].ready.model_copy(update={"token": "clock_source"})}
    )
    return RunSpec(
        name=f"bci_online_seed{seed}", services=services, out_dir=run_dir, may_exit=("user",), lockstep=cfg.lockstep
    )


def calibrate_model(cfg: OnlineConfig, run_dir: Path) -> Path:
    """The calibration block of the session's subject, fitted into a model file (before the session)."""
    method = calibration_method(cfg.decoder)
    run_dir.mkdir(parents=True, exist_ok=True)
    model = run_dir / f"{method}_subject{cfg.seed}.npz"
    # the hybrids classify the decoder's default window; eTRCA or TDCA alone keeps the calibration's
    window = ["--window-s", str(OnlineDecoderConfig().window_s)] if cfg.decoder in HYBRID_DECODERS else []
    command = ["-m", "services.cli", "ssvep", "calibrate", "--method", method, "--subject-seed", str(cfg.seed)]
    subprocess.run([sys.executable, *command, *window, "--out", str(model)], check=True, cwd=REPO)
    return model


def _run_session(cfg: OnlineConfig) -> dict[str, Any]:
    steps = load_script(cfg.scenario)  # fails here, with the file's problem, before anything starts
    spec = session_spec(cfg, Path(cfg.log_dir))
    expected_s = expected_duration_s(steps, per_command_s=4.0)
    spec.wall_timeout_s = 3.0 * expected_s / (cfg.rtf or 1.0) + 300.0
    log.info("session of %d steps, about %.0f s of sim time; run in %s", len(steps), expected_s, spec.run_dir)

    def user_done(ctx: RunContext) -> bool:
        return ctx.exited("user") == 0

    def progress(ctx: RunContext) -> str:
        return f"{ctx.clock.now_s() / expected_s:.0%} of the script"

    outcome = run_stack(spec, user_done, progress)
    figures = score_recording(cfg, outcome.recording)
    figures.update(wall_s=round(outcome.wall_s, 1), real_time_factor=round(outcome.real_time_factor, 2))
    return figures


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m services.experiments.bci_online",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    defaults = OnlineConfig()
    parser.add_argument("--scenario", default=defaults.scenario)
    parser.add_argument("--seed", type=int, default=defaults.seed)
    parser.add_argument(
        "--seeds", default="", help="several subjects, one session each, pooled (e.g. 1000-1002 or 1000,1005)"
    )
    parser.add_argument("--rtf", type=float, default=defaults.rtf, help="the most sim s per wall s (0: max, lockstep)")
    parser.add_argument("--no-lockstep", dest="lockstep", action="store_false", help="the clock at --rtf, no waiting")
    parser.add_argument("--rescore", default="", help="score this recording of a session instead of running one")
    parser.add_argument("--eeg-args", default="", help="extra flags for surrogate eeg, one string")
    parser.add_argument(
        "--decoder",
        default=defaults.decoder,
        help="fbcca (training-free default), cca, or a calibrated decoder: etrca, tdca, etrca+fbcca, tdca+fbcca "
        "(these run the calibration block first)",
    )
    parser.add_argument("--ssvep-args", default="", help="extra flags for surrogate ssvep, one string")
    parser.add_argument("--user-args", default="", help="extra flags for surrogate user, one string")
    parser.add_argument("--warmup-s", type=float, default=defaults.warmup_s)
    parser.add_argument("--log-dir", default="", help="where recordings and logs go (default: a temp dir)")
    parser.add_argument("--json", default="benchmarks/results/bci_online.json", help="where to write the figures")
    return parser


def main(argv: list[str] | None = None) -> int:
    from services.experiments.harness import RunFailed

    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)-7s %(name)s: %(message)s")
    try:
        figures = run_online(args)
    except RunFailed as exc:
        print(f"online session failed: {exc}", file=sys.stderr)
        return 1
    print(format_table(figures))
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps({"online": figures}, indent=2))
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
