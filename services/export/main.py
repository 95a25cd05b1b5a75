"""``surrogate export eeg FILE.mcap --out FILE.edf``: a recording's EEG with its events as EDF+.

EDF+ (not BDF or FIF) because EDFbrowser, MNE (``mne.io.read_raw_edf``), EEGLAB and most clinical
viewers open it, and its annotations carry the events; 16 bits are enough for EEG in µV with a
per-channel range (see :mod:`services.export.edf`). Annotations: ``stimuli set N: ...`` when the
set on offer changes, ``attend ID`` / ``attend none`` (evaluation-only ground truth of the
simulated user), ``intent ID (kind target) z Z`` for each decoded intent, ``EEG gap`` with its
duration where ``first_sample`` jumped (the gap's samples are zero). Onsets are sim time
relative to the first EEG sample.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from services.export.edf import write_edf
from services.export.eeg_events import NoEeg, read_eeg_recording
from services.replay.source import RecordingError


def export_eeg(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(
        prog="surrogate export eeg", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("recording", type=Path, help="MCAP recording (from `surrogate record`)")
    parser.add_argument("--out", type=Path, required=True, help="EDF+ file to write (.edf)")
    args = parser.parse_args(argv)
    if args.out.suffix.lower() != ".edf":
        parser.error(f"--out {args.out}: the EEG export writes EDF+; name the file .edf")
    try:
        recording = read_eeg_recording(args.recording)
        report = write_edf(recording, args.out)
    except (NoEeg, RecordingError, OSError, ValueError) as exc:
        print(f"surrogate export eeg: {exc}", file=sys.stderr)
        return 2
    print(
        f"{report.path}: {report.n_channels} channels {list(recording.channel_names)}, {recording.sample_rate_hz:g} Hz, "
        f"{report.duration_s:.2f} s, {report.annotations} annotations"
        + (
            f" ({report.events_before_start} events before the first sample left out)"
            if report.events_before_start
            else ""
        )
        + (f", {recording.skipped_chunks} inconsistent chunks skipped" if recording.skipped_chunks else "")
    )
    return 0


EXPORTS = {"eeg": export_eeg}


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if not args or args[0] not in EXPORTS:
        print(f"usage: surrogate export {{{','.join(EXPORTS)}}} ...\n\n{__doc__}", file=sys.stderr)
        return 2 if args and args[0] not in ("-h", "--help") else 0
    return EXPORTS[args[0]](args[1:])


if __name__ == "__main__":
    sys.exit(main())
