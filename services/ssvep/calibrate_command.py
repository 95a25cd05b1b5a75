"""``surrogate ssvep calibrate``: the cued calibration block of one subject -> an eTRCA or TDCA
model file (:mod:`services.ssvep.model_file`) for the calibrated decoders of ``surrogate ssvep``.

``--subject-seed N`` synthesises the block in-process (:mod:`services.ssvep.calibration`);
``--from FILE.mcap`` fits a block recorded over the wire
(:mod:`services.ssvep.calibration_recording`).

  surrogate ssvep calibrate --subject-seed 4 --method tdca --out tdca_subject4.npz
  surrogate ssvep calibrate --from block.mcap --method tdca --window-s 2 --out tdca.npz
"""

from __future__ import annotations

import argparse

from services.ssvep.calibration import CALIBRATION_METHODS, CALIBRATION_SESSION_OFFSET, CalibrationConfig, calibrate
from services.ssvep.model_file import save_model
from services.ssvep.online import OnlineDecoderConfig


def calibrate_main(argv: list[str]) -> int:
    """``surrogate ssvep calibrate``: the cued calibration block of one synthetic subject -> model file."""
    d = CalibrationConfig()
    parser = argparse.ArgumentParser(prog="surrogate ssvep calibrate", description=calibrate.__doc__)
    parser.add_argument(
        "--subject-seed", type=int, default=None, help="the synthetic subject (as `surrogate eeg --seed`); or --from"
    )
    parser.add_argument(
        "--from",
        dest="from_recording",
        default=None,
        help="fit from a recorded calibration block (MCAP: bci/eeg, ui/stimuli, ui/cue from `surrogate cue-block`) "
        "instead of synthesising one",
    )
    parser.add_argument(
        "--method",
        default=d.method,
        choices=CALIBRATION_METHODS,
        help=f"etrca (ensemble TRCA, for --decoder etrca and etrca+fbcca) or tdca (for tdca and tdca+fbcca); "
        f"default {d.method}",
    )
    parser.add_argument("--preset", default=d.preset, help="SNR preset: weak, typical, good")
    parser.add_argument("--trials-per-class", type=int, default=d.trials_per_class)
    parser.add_argument(
        "--window-s",
        type=float,
        default=d.window_s,
        help=f"window the model will classify online [s] (default {d.window_s}, for --decoder etrca or tdca; "
        "2.0 for etrca+fbcca and tdca+fbcca)",
    )
    parser.add_argument(
        "--epoch-s", type=float, default=d.epoch_s, help="fitted epoch per trial, from --allowance-s after the cue [s]"
    )
    parser.add_argument(
        "--allowance-s", type=float, default=d.allowance_s, help="cue to epoch start (gaze shift + latency) [s]"
    )
    parser.add_argument(
        "--session-seed",
        type=int,
        default=None,
        help="calibration session seed; default subject seed + 7,000,000 (never an online session's)",
    )
    parser.add_argument(
        "--no-fold",
        action="store_true",
        help="templates as the plain mean of the epochs (Nakanishi 2018) rather than also folded over "
        "every stimulus period the epochs hold",
    )
    parser.add_argument("--out", required=True, help="model file to write (.npz)")
    args = parser.parse_args(argv)
    cfg = CalibrationConfig(
        method=args.method,
        preset=args.preset,
        trials_per_class=args.trials_per_class,
        window_s=args.window_s,
        allowance_s=args.allowance_s,
        epoch_s=args.epoch_s,
        fold_periods=not args.no_fold,
    )
    if (args.subject_seed is None) == (args.from_recording is None):
        parser.error("give either --subject-seed N (synthesise the block) or --from FILE.mcap (a recorded block)")
    if args.from_recording is not None:
        from services.ssvep.calibration_recording import calibrate_from_main

        return calibrate_from_main(args.from_recording, cfg, args.out, OnlineDecoderConfig().channel_names)
    model = calibrate(args.subject_seed, cfg, args.session_seed)
    session = args.subject_seed + CALIBRATION_SESSION_OFFSET if args.session_seed is None else args.session_seed
    path = save_model(
        args.out,
        model,
        OnlineDecoderConfig().channel_names,
        subject_seed=args.subject_seed,
        session_seed=session,
        trials_per_class=args.trials_per_class,
        preset=args.preset,
    )
    print(
        f"{'TDCA' if args.method == 'tdca' else 'eTRCA'} model of subject {args.subject_seed} ({args.preset}, {args.trials_per_class} trials/class, "
        f"window {args.window_s} s, {len(model.rejected_trials_)} epochs rejected) written to {path}"
    )
    return 0
