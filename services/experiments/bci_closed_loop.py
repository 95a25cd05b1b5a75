"""The online BCI session without the bus: a fast, deterministic stand-in for :mod:`bci_online`.

The same pieces as the running stack, called directly in one process on sim time: the scenario's
stimulus set (:mod:`services.ui.stimulus_file`), the simulated user following the scenario
(:class:`services.user.behaviour.SimulatedUser`: gaze shift, dwell until the intent plus reaction
time, look away between commands), the EEG synthesizer of one seeded subject fed what the user
attends, and :class:`services.ssvep.online.OnlineDecoder` fed 32-sample chunks; each intent goes
back to the user, as ``bci/intent`` does in the stack (closed loop). Scored exactly as the online
experiment (:mod:`services.experiments.bci_online_metrics`, first ``warmup_s`` skipped).

What it leaves out: message latency and scheduling between processes (in the stack the intent
is stamped with the window's end time too, so delays agree to within a chunk; see docs/bci.md).
A 5-minute session of one subject takes ~5-10 s of CPU, so decision rules can be tuned on many
subjects: development subjects are seeds < 100, unseen subjects seeds >= 1000::

    python -m services.experiments.bci_closed_loop --seeds 1000-1023 --jobs 2 --json benchmarks/results/bci_closed_loop.json
    python -m services.experiments.bci_closed_loop --seeds 0-23 --threshold-z 6 --agreeing-windows 2
"""

from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

from schemas.base import Header
from schemas.bci import Intent, StimulusSet
from services.eeg.stimuli import timings_from_set
from services.eeg.subject import SubjectModel
from services.eeg.synthesizer import EegSynthesizer
from services.experiments.bci_online_metrics import AttentionEvent, IntentEvent, figures_of, score_session
from services.experiments.seeds import parse_seeds
from services.ssvep.calibration import CalibrationConfig, calibrate
from services.ssvep.decision import DEFAULT_RULES, DecisionConfig
from services.ssvep.online import (
    CALIBRATED_DECODERS,
    DEFAULT_REST_REFIT_S,
    HYBRID_DECODERS,
    TEMPLATE_DECODERS,
    Chunk,
    OnlineDecoder,
    OnlineDecoderConfig,
    calibration_method,
)
from services.ui.offer import StimulusOffer
from services.ui.stimulus_file import load_menu
from services.user.behaviour import BehaviourParams, SimulatedUser
from services.user.gaze import GazeShift
from services.user.script import load_script

CHUNK_SAMPLES = 32


@dataclass(frozen=True)
class ClosedLoopConfig:
    scenario: str = "compose/scenarios/bci_online.yaml"
    preset: str = "typical"
    warmup_s: float = 30.0
    """Sim seconds skipped at the start, as ``bci_online``'s ``warmup_s`` (the rest calibration)."""
    within_s: float = 2.5
    late_grace_s: float = 1.0
    decoder: OnlineDecoderConfig = field(default_factory=OnlineDecoderConfig)
    calibration: CalibrationConfig = field(default_factory=CalibrationConfig)
    """Calibrated decoders: the cued calibration block run first for the same subject (its own session
    seed); its ``method`` is set from the decoder."""


def run_subject(seed: int, cfg: ClosedLoopConfig) -> dict[str, Any]:
    """One closed-loop session of subject ``seed`` (subject, session noise and gaze jitter seeded
    by ``seed``, as ``bci_online --seed``); the online figures plus the subject's SNR [dB]."""
    offer_menu = StimulusOffer(load_menu(cfg.scenario))
    offer: StimulusSet = offer_menu.message(Header(stamp_ns=0))
    user = SimulatedUser(
        load_script(cfg.scenario), GazeShift(0.5, 0.1, min_s=0.2, max_s=1.2, seed=seed), BehaviourParams()
    )
    subject = SubjectModel.sample(seed, cfg.preset)
    synth = EegSynthesizer(subject, session_seed=seed)
    synth.show_stimuli(timings_from_set(offer), 0.0)
    model = None
    if cfg.decoder.decoder in CALIBRATED_DECODERS:
        method = calibration_method(cfg.decoder.decoder)
        model = calibrate(seed, replace(cfg.calibration, preset=cfg.preset, method=method))
    decoder = OnlineDecoder(cfg.decoder, model=model)
    decoder.set_stimuli(offer.set_id, timings_from_set(offer))
    by_id = {s.id: s for s in offer.stimuli}
    attention: list[AttentionEvent] = []
    intents: list[IntentEvent] = []
    attended: str | None = "?"
    seq = 0
    fs = synth.sample_rate_hz
    while not user.done:
        now_s = synth.next_sample / fs
        gaze = user.update(now_s, offer)
        stimulus_id = gaze.stimulus.id if gaze.stimulus is not None else ""
        if stimulus_id != attended:
            attended = stimulus_id
            synth.attend(stimulus_id or None, now_s)
            attention.append(AttentionEvent(now_s, stimulus_id, gaze.intention))
        first = synth.next_sample
        chunk = Chunk(synth.read(CHUNK_SAMPLES), subject.channel_names, fs, first, seq, first / fs)
        seq += 1
        for window in decoder.push(chunk).windows:
            if window.selected is None:
                continue
            chosen = by_id[window.stimulus_ids[window.selected]]
            intents.append(IntentEvent(window.end_time_s, chosen.id))
            user.on_intent(
                Intent(
                    header=Header(stamp_ns=round(window.end_time_s * 1e9)),
                    set_id=window.set_id,
                    stimulus_id=chosen.id,
                    frequency_hz=chosen.frequency_hz,
                    kind=chosen.kind,
                    target=chosen.target,
                    confidence=0.0,
                ),
                window.end_time_s,
            )
    end_s = synth.next_sample / fs
    start_s = attention[0].stamp_s + cfg.warmup_s
    score = score_session(attention, intents, start_s, end_s, cfg.late_grace_s)
    figures: dict[str, Any] = figures_of(score, end_s - start_s, cfg.within_s, cfg.late_grace_s)
    figures.update(seed=seed, snr_db=round(subject.snr_db, 2))
    return figures


def _job(args: tuple[int, ClosedLoopConfig]) -> dict[str, Any]:
    return run_subject(*args)


def pooled(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Figures over all subjects' commands and rest pooled (not a mean of per-subject rates)."""
    n = sum(r["n_commands"] for r in rows)
    during = sum(r["n_intents_during_commands"] for r in rows)
    rest_min = sum(r["rest_minutes"] for r in rows)
    return {
        "recognised_within_2_5s": sum(r["n_recognised_within"] for r in rows) / n if n else 0.0,
        "false_activations_per_min": sum(r["n_false_activations"] for r in rows) / rest_min if rest_min else 0.0,
        "wrong_command_rate": sum(r["n_wrong"] for r in rows) / during if during else 0.0,
        "recognised_fraction": sum(r["n_recognised"] for r in rows) / n if n else 0.0,
        "n_subjects": len(rows),
        "n_commands": n,
        "n_false_activations": sum(r["n_false_activations"] for r in rows),
        "n_wrong": sum(r["n_wrong"] for r in rows),
        "rest_minutes": rest_min,
        "subjects_meeting_85": sum(r["recognised_within_2_5s"] >= 0.85 for r in rows),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m services.experiments.bci_closed_loop",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    base = ClosedLoopConfig()
    parser.add_argument("--seeds", default="1000-1011", help="subject seeds, e.g. 0-23 or 1000-1011,2000")
    parser.add_argument("--preset", default=base.preset)
    parser.add_argument("--scenario", default=base.scenario)
    parser.add_argument(
        "--decoder",
        default=base.decoder.decoder,
        choices=sorted(DEFAULT_RULES),
        help="fbcca, cca, or a calibrated decoder (etrca, tdca, etrca+fbcca, tdca+fbcca: calibrated per subject first)",
    )
    parser.add_argument(
        "--window-s",
        type=float,
        default=None,
        help=f"decoded window [s]; default {base.decoder.window_s} (fbcca, cca, {', '.join(HYBRID_DECODERS)}), "
        f"{base.calibration.window_s} ({', '.join(TEMPLATE_DECODERS)})",
    )
    parser.add_argument(
        "--rest-refit-s",
        type=float,
        default=None,
        help="refit the rest statistics every this many seconds (0: never); default per decoder "
        + ", ".join(f"{k} {v:g}" for k, v in DEFAULT_REST_REFIT_S.items()),
    )
    parser.add_argument(
        "--calibration-trials",
        type=int,
        default=base.calibration.trials_per_class,
        help="calibrated decoders: cued calibration trials per class",
    )
    parser.add_argument(
        "--no-fold", action="store_true", help="templates as the plain mean of the calibration epochs (eTRCA, TDCA)"
    )
    parser.add_argument("--hop-s", type=float, default=base.decoder.hop_s)
    for flag, attr, kind in (
        ("--threshold-z", "threshold_z", float),
        ("--margin-z", "margin_z", float),
        ("--agreeing-windows", "agreeing_windows", int),
        ("--dead-time-s", "dead_time_s", float),
    ):
        defaults = ", ".join(f"{name} {getattr(rule, attr)}" for name, rule in DEFAULT_RULES.items())
        parser.add_argument(flag, type=kind, default=None, help=f"default per decoder: {defaults}")
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--json", default="", help="write per-subject and pooled figures here")
    args = parser.parse_args(argv)
    calibrated = args.decoder in CALIBRATED_DECODERS
    if args.window_s is None:
        args.window_s = base.calibration.window_s if args.decoder in TEMPLATE_DECODERS else base.decoder.window_s
    if args.rest_refit_s is None:
        args.rest_refit_s = DEFAULT_REST_REFIT_S[args.decoder]
    rule = DEFAULT_RULES[args.decoder]
    decision = DecisionConfig(
        rule.threshold_z if args.threshold_z is None else args.threshold_z,
        rule.margin_z if args.margin_z is None else args.margin_z,
        rule.agreeing_windows if args.agreeing_windows is None else args.agreeing_windows,
        rule.dead_time_s if args.dead_time_s is None else args.dead_time_s,
    )
    cfg = replace(
        base,
        preset=args.preset,
        scenario=args.scenario,
        calibration=replace(
            base.calibration,
            window_s=args.window_s,
            trials_per_class=args.calibration_trials,
            fold_periods=not args.no_fold,
        ),
        decoder=replace(
            base.decoder,
            decoder=args.decoder,
            window_s=args.window_s,
            hop_s=args.hop_s,
            decision=decision,
            rest_refit_s=args.rest_refit_s,
        ),
    )
    seeds = parse_seeds(args.seeds)
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        rows = list(pool.map(_job, [(s, cfg) for s in seeds]))
    print(f"{'seed':>5} {'SNR dB':>6} {'<=2.5 s':>8} {'FA/min':>7} {'wrong':>6} {'median s':>8}")
    for r in rows:
        med = "-" if r["median_delay_s"] is None else f"{r['median_delay_s']:.2f}"
        print(
            f"{r['seed']:>5} {r['snr_db']:>6.1f} {100 * r['recognised_within_2_5s']:>7.1f}% "
            f"{r['false_activations_per_min']:>7.2f} {100 * r['wrong_command_rate']:>5.1f}% {med:>8}"
        )
    total = pooled(rows)
    print(
        f"pooled over {total['n_subjects']} subjects, {total['n_commands']} commands, {total['rest_minutes']:.0f} min of rest: "
        f"{100 * total['recognised_within_2_5s']:.1f} % within 2.5 s (target >= 85 %), "
        f"{total['false_activations_per_min']:.3f} FA/min (<= 0.3), {100 * total['wrong_command_rate']:.2f} % wrong (<= 1 %); "
        f"{total['subjects_meeting_85']} subjects at >= 85 %"
    )
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        config = {
            "seeds": args.seeds,
            "preset": args.preset,
            "scenario": args.scenario,
            "decoder": args.decoder,
            "calibration_trials_per_class": args.calibration_trials if calibrated else 0,
            "folded_templates": calibrated and not args.no_fold,
            "window_s": args.window_s,
            "hop_s": args.hop_s,
            "rest_refit_s": args.rest_refit_s,
            "decision": asdict(decision),
        }
        Path(args.json).write_text(json.dumps({"config": config, "pooled": total, "subjects": rows}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
