"""The online BCI evaluation: a scripted session in the running stack, scored from its recording.

``run_online(args) -> dict`` runs the BCI stack on the experiment harness
(:mod:`services.experiments.harness`): router, recorder, ui, eeg, ssvep and the simulated user
following ``--scenario``, every one its own OS process, with the clock source as the lockstep
master (each tick waits for ui, user, eeg and ssvep to answer it, so the session is the same on
a loaded machine). When the user has finished its script the stack stops and the session is
scored from the recording (``user/attention`` is the ground truth, ``bci/intent`` what the
decoder said): ``recognised_within_2_5s``, ``false_activations_per_min``, ``wrong_command_rate``,
counts and the median delay from gaze arrival to intent
(:mod:`services.experiments.bci_online_metrics`). ``rescore=PATH`` scores a recording again
without running anything. ``surrogate experiment bci`` puts the figures under ``"online"``;
standalone::

    python -m services.experiments.bci_online --rtf 1 --json benchmarks/results/bci_online.json
"""

from __future__ import annotations

import argparse
import json
import logging
import statistics
import subprocess
import sys
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from schemas.bci import Attention, Intent, SsvepScores
from schemas.robot import Clock
from services.experiments.bci_online_metrics import AttentionEvent, IntentEvent, figures_of, score_session
from services.experiments.harness import REPO, RunContext, RunSpec, read_recording, run_stack, service
from services.experiments.seeds import parse_seeds
from services.ssvep.online import CALIBRATED_DECODERS, HYBRID_DECODERS, OnlineDecoderConfig, calibration_method
from services.user.script import expected_duration_s, load_script

log = logging.getLogger("surrogate.experiment.bci_online")
REPO_ROOT = REPO
PARTICIPANTS = ("ui", "eeg", "ssvep", "user")
"""Lockstep participants of the BCI stack (the clock source waits for each of them every tick)."""
DEFAULT_EEG = ("surrogate", "eeg")


class OnlineConfig(BaseModel):
    """What an online session runs and how it is scored."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    scenario: str = "compose/scenarios/bci_online.yaml"
    seed: int = Field(
        default=1000,
        ge=0,
        description="seed of the simulated user and the EEG subject (typical preset); "
        "seeds >= 1000 are subjects no decoder default was tuned on (development subjects are < 100)",
    )
    seeds: str = Field(
        default="",
        pattern=r"^[0-9,\- ]*$",
        description="several subject seeds (e.g. '1000-1002'): one session each, figures pooled; overrides seed",
    )
    rtf: float = Field(
        default=1.0,
        ge=0,
        description="the most sim seconds per wall second of the lockstep clock (0: as fast as it goes)",
    )
    lockstep: bool = Field(default=True, description="run in lockstep (deterministic); off: the clock at --rtf")
    rescore: str = Field(default="", description="score this recording of a session instead of running one")
    eeg_command: tuple[str, ...] = DEFAULT_EEG
    """How to start the EEG source (a stack-file command); tests substitute a stand-in."""
    ssvep_command: tuple[str, ...] = ("surrogate", "ssvep")
    eeg_args: tuple[str, ...] = ()
    """Extra flags for ``surrogate eeg`` (e.g. ``--preset typical``)."""
    ssvep_args: tuple[str, ...] = ()
    decoder: str = Field(
        default="fbcca",
        pattern=r"^(fbcca|cca|etrca|etrca\+fbcca|tdca|tdca\+fbcca)$",
        description="ssvep decoder; the calibrated ones (etrca, tdca, etrca+fbcca, tdca+fbcca) first run "
        "`surrogate ssvep calibrate` for the same "
        "subject seed (its own session seed) and pass --decoder ... --model to the ssvep service",
    )
    user_args: tuple[str, ...] = ()
    ui_args: tuple[str, ...] = ("--view-rate-hz", "5")
    within_s: float = Field(default=2.5, gt=0)
    late_grace_s: float = Field(
        default=1.0, ge=0, description="an intent this soon after the gaze left still counts for it [s]"
    )
    warmup_s: float = Field(
        default=30.0,
        ge=0,
        description="sim seconds ignored at the start: the decoder's rest calibration (ssvep --rest-calibration-s) [s]",
    )
    log_dir: str = Field(default="", description="where each session's recording and logs go (default: a temp dir)")


def config_from(args: object) -> OnlineConfig:
    """An :class:`OnlineConfig` from an argparse namespace, a mapping, or a config.

    Reads the fields of :class:`OnlineConfig` by name; ``online_<field>`` wins over ``<field>`` (so
    a shared parser can keep, say, its offline ``--seed`` apart); other names are ignored; ``None``
    keeps the default; ``*_args`` may be one string of flags."""
    if isinstance(args, OnlineConfig):
        return args
    values: Mapping[str, Any] = args if isinstance(args, Mapping) else vars(args)
    chosen: dict[str, Any] = {}
    for name in OnlineConfig.model_fields:
        for key in (name, f"online_{name}"):
            if values.get(key) is not None:
                chosen[name] = values[key]
    for name in ("eeg_args", "ssvep_args", "user_args", "ui_args", "eeg_command", "ssvep_command"):
        if isinstance(chosen.get(name), str):
            chosen[name] = tuple(str(chosen[name]).split())
    return OnlineConfig(**chosen)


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


def pooled_sessions(sessions: list[dict[str, Any]]) -> dict[str, Any]:
    """Figures of several sessions pooled over their commands and rest, with each session's own."""
    n = sum(s["n_commands"] for s in sessions)
    during = sum(s["n_intents_during_commands"] for s in sessions)
    rest_min = sum(s["rest_minutes"] for s in sessions)
    delays = sorted(c["delay_s"] for s in sessions for c in s["commands"] if c["delay_s"] is not None)
    counts = ("n_commands", "n_recognised", "n_recognised_within", "n_wrong", "n_intents_during_commands")
    figures: dict[str, Any] = {k: sum(s[k] for s in sessions) for k in (*counts, "n_false_activations", "n_repeats")}
    figures.update(
        recognised_within_2_5s=figures["n_recognised_within"] / n if n else 0.0,
        false_activations_per_min=figures["n_false_activations"] / rest_min if rest_min else 0.0,
        wrong_command_rate=figures["n_wrong"] / during if during else 0.0,
        recognised_fraction=figures["n_recognised"] / n if n else 0.0,
        median_delay_s=statistics.median(delays) if delays else None,
        rest_minutes=rest_min,
        seeds=[s["seed"] for s in sessions],
        decoder=sessions[0]["decoder"] if sessions else "",
        sessions=sessions,
    )
    return figures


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


def score_recording(cfg: OnlineConfig, recording: Path) -> dict[str, Any]:
    """The session's figures from its recording: ``user/attention`` against ``bci/intent``."""
    attention: list[AttentionEvent] = []
    intents: list[IntentEvent] = []
    scores = 0
    last_s = 0.0
    for item in read_recording(recording, types=(Attention, Intent, SsvepScores, Clock)):
        stamp_s = item.message.header.stamp_ns * 1e-9  # type: ignore[attr-defined]
        if isinstance(item.message, Attention):
            attention.append(AttentionEvent(stamp_s, item.message.stimulus_id, item.message.intention))
        elif isinstance(item.message, Intent):
            intents.append(IntentEvent(stamp_s, item.message.stimulus_id))
        elif isinstance(item.message, SsvepScores):
            scores += 1
        else:
            last_s = max(last_s, stamp_s)
    if not attention:
        raise RuntimeError(f"no user/attention in {recording}: did the simulated user run?")
    attention.sort(key=lambda a: a.stamp_s)
    intents.sort(key=lambda i: i.stamp_s)
    end_s = max(last_s, attention[-1].stamp_s)
    start_s = attention[0].stamp_s + cfg.warmup_s
    score = score_session(attention, intents, start_s, end_s, cfg.late_grace_s)
    figures: dict[str, Any] = figures_of(score, end_s - start_s, cfg.within_s, cfg.late_grace_s)
    figures["false_activation_times_s"] = [round(i.stamp_s, 3) for i in score.false_activations]
    commands = [
        {
            "stimulus_id": s.stimulus_id,
            "intention": s.intention,
            "gaze_arrival_s": round(s.arrival_s, 3),
            "gaze_left_s": round(s.end_s, 3),
            "delay_s": None if s.first_correct_delay_s is None else round(s.first_correct_delay_s, 3),
            "intents": [i.stimulus_id for i in s.intents],
        }
        for s in score.segments
    ]
    figures.update(
        {
            "scores_received": scores,
            "rtf": cfg.rtf,
            "lockstep": cfg.lockstep,
            "seed": cfg.seed,
            "decoder": cfg.decoder,
            "scenario": cfg.scenario,
            "recording": str(recording),
            "commands": commands,
        }
    )
    return figures


def format_table(figures: Mapping[str, Any]) -> str:
    """A readable summary of :func:`run_online`'s figures, with the issue's targets."""
    median = figures.get("median_delay_s")
    rows = [
        (
            "recognised within 2.5 s of gaze arrival",
            f"{100 * figures['recognised_within_2_5s']:.1f} %",
            f"{figures['n_recognised_within']}/{figures['n_commands']}",
            ">= 85 %",
        ),
        (
            "false activations per minute of rest",
            f"{figures['false_activations_per_min']:.2f}",
            f"{figures['n_false_activations']} in {figures['rest_minutes']:.1f} min",
            "<= 0.3",
        ),
        (
            "wrong commands",
            f"{100 * figures['wrong_command_rate']:.1f} %",
            f"{figures['n_wrong']}/{figures['n_intents_during_commands']}",
            "<= 1 %",
        ),
        (
            "median delay gaze arrival -> intent",
            "-" if median is None else f"{median:.2f} s",
            f"{figures['n_recognised']} recognised",
            "",
        ),
    ]
    width = max(len(r[0]) for r in rows)
    lines = [f"{'online BCI':<{width}}  {'measured':>9}  {'counts':<22}  target"]
    lines += [f"{a:<{width}}  {b:>9}  {c:<22}  {d}" for a, b, c, d in rows]
    return "\n".join(lines)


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
