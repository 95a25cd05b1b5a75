"""``surrogate experiment``: run an experiment and write its report (table, JSON, plots).

Sub-commands:

- ``bci``: offline SSVEP evaluation (:mod:`services.experiments.bci_offline`) and the online run
  in the stack on the experiment harness (:mod:`services.experiments.bci_online`, in lockstep):
  by default ``--online-decoder tdca+fbcca`` on subject seeds 1000-1005 (``--online-seeds``),
  pooled. Writes ``bci.json``, ``bci_accuracy.png``, ``bci_itr.png`` and ``bci_online.png``.

- ``drink``, ``raise-arm``: seed 001's two experiments end to end (:mod:`services.experiments.assist_run`).

- ``vision``: markers, SLAM drift, the object memory and false detections against ground truth
  (:mod:`services.experiments.vision`).

A part of the stack that crashes, or a run that cannot finish, ends the command with a non-zero
status that names it (the figures gathered so far are still written); a misspelt flag is an error.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from services.experiments.bci_offline import DECODERS, PRESETS, WINDOWS_S, OfflineConfig, format_table, run_offline

REPO = Path(__file__).resolve().parents[2]
DEFAULT_BCI_DIR = REPO / "recordings" / "experiments" / "bci"


def plot_offline(offline: dict, out_dir: Path) -> list[Path]:  # type: ignore[type-arg]
    """Accuracy and ITR against window length, one panel per preset, one line per decoder."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    presets = list(next(iter(offline.values())))
    for metric, label, name in (
        ("accuracy", "accuracy [%]", "bci_accuracy.png"),
        ("itr_bits_per_min", "ITR [bits/min]", "bci_itr.png"),
    ):
        fig, axes = plt.subplots(1, len(presets), figsize=(4.2 * len(presets), 3.6), sharey=True, squeeze=False)
        for ax, preset_name in zip(axes[0], presets, strict=True):
            for decoder, table in offline.items():
                cells = table[preset_name]
                windows = [float(w) for w in cells]
                values = [cells[w][metric] * (100 if metric == "accuracy" else 1) for w in cells]
                ax.plot(windows, values, marker="o", label=decoder)
            ax.set_title(f"{preset_name} preset")
            ax.set_xlabel("window [s]")
            ax.grid(alpha=0.3)
        axes[0][0].set_ylabel(label)
        axes[0][-1].legend()
        fig.suptitle("SSVEP decoding on unseen synthetic subjects (4 classes, 6/8/9/10 Hz)")
        fig.tight_layout()
        path = out_dir / name
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


def plot_online(online: dict, out_dir: Path) -> Path:  # type: ignore[type-arg]
    """Per session: commands recognised within 2.5 s; and every command's delay from gaze arrival."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sessions = online.get("sessions") or [online]
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 3.6))
    seeds = [str(s["seed"]) for s in sessions]
    left.bar(seeds, [100 * s["recognised_within_2_5s"] for s in sessions], color="tab:blue")
    left.axhline(85, color="tab:red", ls="--", label="target 85 %")
    left.set(xlabel="subject seed", ylabel="recognised within 2.5 s [%]", ylim=(0, 105))
    left.legend(loc="lower right")
    delays = [c["delay_s"] for s in sessions for c in s["commands"] if c["delay_s"] is not None]
    right.hist(delays, bins=24, color="tab:green")
    right.axvline(2.5, color="tab:red", ls="--", label="2.5 s")
    right.set(xlabel="gaze arrival -> intent [s]", ylabel="commands")
    right.legend()
    fig.suptitle(
        f"online BCI ({online.get('decoder', '')}), pooled {100 * online['recognised_within_2_5s']:.1f} % within 2.5 s, "
        f"{online['false_activations_per_min']:.2f} false activations/min, {100 * online['wrong_command_rate']:.1f} % wrong"
    )
    fig.tight_layout()
    path = out_dir / "bci_online.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


ONLINE_DEFAULTS = {"online_decoder": "tdca+fbcca", "online_seeds": "1000-1005", "online_rtf": 0.0}
"""What ``surrogate experiment bci`` measures online unless told otherwise (``--online-decoder fbcca``,
``--online-seeds 1000``, ``--online-rtf 1``, ...): the best online decoder, calibrated per subject,
on six subjects no default was tuned on, in lockstep as fast as the stack goes (everything runs on
sim time). Six, not three: with three sessions (72 commands, 9 min of rest) one event moves the
wrong-command rate by 1.4 % and the false-activation rate by 0.11/min, too coarse for targets of
1 % and 0.3/min."""


class OnlinePartFailed(RuntimeError):
    """The online run did not complete (a service crashed, a session timed out)."""


def run_online_part(args: argparse.Namespace) -> dict:  # type: ignore[type-arg]
    from services.experiments.bci_online import format_table, run_online
    from services.experiments.harness import RunFailed

    for name, value in ONLINE_DEFAULTS.items():
        chosen = name == "online_seeds" and getattr(args, "online_seed", None) is not None  # one subject asked for
        if getattr(args, name, None) is None and not chosen:
            setattr(args, name, value)
    try:
        figures = dict(run_online(args))
    except RunFailed as exc:
        raise OnlinePartFailed(str(exc)) from None
    print(format_table(figures))
    return figures


def cmd_bci(args: argparse.Namespace) -> int:
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    json_path = Path(args.json) if args.json else out_dir / "bci.json"
    report: dict[str, object] = {}
    if not args.online_only:
        cfg = OfflineConfig(
            presets=tuple(args.presets),
            windows_s=tuple(args.windows) if args.windows else ((1.0, 2.0) if args.quick else WINDOWS_S),
            n_subjects=args.subjects if args.subjects else (2 if args.quick else OfflineConfig.n_subjects),
            test_trials=4 if args.quick else OfflineConfig.test_trials,
            rest_s=60.0 if args.quick else 120.0,
            jobs=args.jobs,
        )
        started = time.monotonic()
        print(
            f"offline: {cfg.n_subjects} subjects x {len(cfg.presets)} presets, windows {list(cfg.windows_s)} s ...",
            flush=True,
        )
        report.update(run_offline(cfg))
        print(format_table(report["offline"]))  # type: ignore[arg-type]
        print(f"(offline part took {time.monotonic() - started:.0f} s)")
    failure = None
    if args.no_online:
        report["online"] = {"available": False, "reason": "skipped (--no-online)"}
    else:
        try:
            report["online"] = run_online_part(args)
        except OnlinePartFailed as exc:
            failure = str(exc)
            report["online"] = {"available": False, "failed": failure}
    json_path.parent.mkdir(parents=True, exist_ok=True)
    json_path.write_text(json.dumps(report, indent=1))
    print(f"wrote {json_path}")
    if "offline" in report and not args.no_plots:
        for path in plot_offline(report["offline"], out_dir):  # type: ignore[arg-type]
            print(f"wrote {path}")
    online_figures = report.get("online")
    if isinstance(online_figures, dict) and "recognised_within_2_5s" in online_figures and not args.no_plots:
        print(f"wrote {plot_online(online_figures, out_dir)}")
    if failure is not None:
        print(f"surrogate experiment bci: the online part failed: {failure}", file=sys.stderr)
        return 1
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="surrogate experiment", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = parser.add_subparsers(dest="experiment", required=True)
    bci = sub.add_parser("bci", help="SSVEP BCI: offline accuracy/ITR per decoder and preset, and the online run")
    bci.add_argument("--json", help="where to write the figures (default OUT/bci.json)")
    bci.add_argument("--out", default=str(DEFAULT_BCI_DIR), help=f"report directory (default {DEFAULT_BCI_DIR})")
    bci.add_argument("--quick", action="store_true", help="2 subjects, windows 1 and 2 s, fewer trials (for tests)")
    bci.add_argument("--subjects", type=int, help="subjects per preset (default 10)")
    bci.add_argument("--presets", nargs="+", default=list(PRESETS), choices=list(PRESETS))
    bci.add_argument("--windows", nargs="+", type=float, help=f"window lengths [s] (default {list(WINDOWS_S)})")
    bci.add_argument("--jobs", type=int, default=2, help="worker processes for the offline part (default 2)")
    bci.add_argument("--no-online", action="store_true", help="skip the online part")
    bci.add_argument("--online-only", action="store_true", help="skip the offline part")
    bci.add_argument("--no-plots", action="store_true")
    online = bci.add_argument_group("online part (the stack on the experiment harness)")
    online.add_argument("--online-decoder", help=f"decoder (default {ONLINE_DEFAULTS['online_decoder']})")
    online.add_argument("--online-seeds", help=f"subject seeds, pooled (default {ONLINE_DEFAULTS['online_seeds']})")
    online.add_argument("--online-seed", type=int, help="one subject seed instead of --online-seeds")
    online.add_argument("--online-rtf", type=float, help="the most sim s per wall s (default 0: as fast as it goes)")
    online.add_argument("--online-no-lockstep", dest="online_lockstep", action="store_false", default=None,
                        help="run the clock at --online-rtf without waiting for the services")  # fmt: skip
    online.add_argument("--online-scenario", help="scenario file of the session")
    online.add_argument("--online-warmup-s", type=float, help="sim seconds ignored at the start")
    online.add_argument("--online-log-dir", help="where each session's recording and logs go")
    online.add_argument("--online-rescore", help="score this recording of a session instead of running one")
    for part in ("eeg", "ssvep", "user", "ui"):
        online.add_argument(f"--online-{part}-args", help=f"extra flags for surrogate {part}, one string")
    bci.set_defaults(func=cmd_bci, decoders=list(DECODERS))
    from services.experiments import vision

    vision.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "placing-giving":  # its own parser: services/experiments/placing_giving.py
        from services.experiments.placing_giving import main as placing_giving

        return placing_giving(argv[1:])
    if argv and argv[0] in ("drink", "raise-arm"):  # their own parsers: services/experiments/assist_run.py
        from services.experiments.assist_run import main as assist

        return assist(argv[0], argv[1:])
    args = build_parser().parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
