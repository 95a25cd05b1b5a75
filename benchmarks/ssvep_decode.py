"""Cost of SSVEP decoding per window and of EEG synthesis per second of signal, on one core.

Decode cost is the decoder's ``decision_function`` on one already filtered window (the online
service filters the stream causally once per chunk; that cost is reported separately as
``filter_bank`` per second of signal). ``etrca+fbcca`` and ``tdca+fbcca`` are the whole per-window
work of the combined online decoders: ensemble TRCA or TDCA on the five nested tails plus
filter-bank CCA. Run::

    python benchmarks/ssvep_decode.py [--window 2.0] [--repeats 200] [--json PATH]

Prints medians (the machine is shared; medians are steadier than means) and writes
``{DECODER: {"ms_per_decode", ...}, "synthesis": {...}, "filter_bank": {...}}``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")  # one core, before numpy loads BLAS
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import numpy as np

from services.eeg.stimuli import StimulusTiming
from services.eeg.subject import SubjectModel
from services.eeg.synthesizer import EegSynthesizer
from services.ssvep.cca import CCA
from services.ssvep.fbcca import FilterBankCCA
from services.ssvep.filterbank import FilterBankDesign, StreamingFilterBank
from services.ssvep.online import OnlineDecoderConfig
from services.ssvep.tdca import TDCA
from services.ssvep.templates import PhaseLockedTemplates
from services.ssvep.trca import TRCA

DEFAULT_JSON = Path(__file__).resolve().parent / "results" / "ssvep_decode.json"
FREQUENCIES_HZ = (6.0, 8.0, 9.0, 10.0)
FS = 256.0


def median_ms(fn, repeats: int) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    """(median, 90th percentile) wall time of ``fn()`` in ms, after a warm-up call."""
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(times), float(np.percentile(times, 90))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--window", type=float, default=2.0, help="window length [s] (default 2.0)")
    parser.add_argument("--repeats", type=int, default=200)
    parser.add_argument("--json", type=Path, default=DEFAULT_JSON)
    args = parser.parse_args(argv)

    subject = SubjectModel.sample(0, "typical")
    synth = EegSynthesizer(subject, session_seed=0)
    stimuli = tuple(StimulusTiming(f"s{k}", f, 0.0) for k, f in enumerate(FREQUENCIES_HZ))
    synth.show_stimuli(stimuli, 0.0)
    synth.attend("s1", 0.0)
    n = round(args.window * FS)

    # synthesis: 8 chunks of 32 samples = 1 s of signal, as the service produces it
    synth_ms, synth_p90 = median_ms(lambda: [synth.read(32) for _ in range(8)], max(20, args.repeats // 4))
    fb = StreamingFilterBank(FilterBankDesign(), len(subject.channel_names))
    second = synth.read(256)
    filter_ms, filter_p90 = median_ms(
        lambda: [fb.push(second[:, i : i + 32]) for i in range(0, 256, 32)], max(20, args.repeats // 4)
    )

    calibration = np.stack([fb.push(synth.read(n + 128)) for _ in range(24)])
    labels = np.repeat(np.arange(4), 6)
    window = np.stack([fb.push(synth.read(n))])
    phases = np.zeros((1, 4))
    decoders = {
        "cca": CCA(FREQUENCIES_HZ, FS).fit(),
        "fbcca": FilterBankCCA(FREQUENCIES_HZ, FS).fit(),
        "trca": TRCA(FREQUENCIES_HZ, args.window, FS, ensemble=False).fit(calibration, labels),
        "etrca": TRCA(FREQUENCIES_HZ, args.window, FS, ensemble=True).fit(calibration, labels),
        "tdca": TDCA(FREQUENCIES_HZ, args.window, FS).fit(calibration, labels),
    }
    hybrid_trca = TRCA(FREQUENCIES_HZ, args.window, FS, ensemble=True, fold_periods=True).fit(calibration, labels)
    hybrid_fbcca = decoders["fbcca"]
    tails = sorted({round(t * FS) for t in OnlineDecoderConfig().hybrid_tails_s if t <= args.window}, reverse=True)

    def hybrid() -> None:  # what `--decoder etrca+fbcca` computes per window
        hybrid_trca.tail_decision_function(window, phases, tails)
        hybrid_fbcca.decision_function(window)

    hybrid_tdca = decoders["tdca"]

    def tdca_hybrid() -> None:  # what `--decoder tdca+fbcca` computes per window
        hybrid_tdca.tail_decision_function(window, phases, tails)
        hybrid_fbcca.decision_function(window)

    results: dict[str, dict[str, float]] = {}
    for name, decoder in decoders.items():
        if isinstance(decoder, PhaseLockedTemplates):
            fn = lambda d=decoder: d.decision_function(window, phases)  # noqa: E731
        else:
            fn = lambda d=decoder: d.decision_function(window)  # noqa: E731
        med, p90 = median_ms(fn, args.repeats)
        results[name] = {"ms_per_decode": med, "p90_ms": p90, "window_s": args.window}
    med, p90 = median_ms(hybrid, args.repeats)
    results["etrca+fbcca"] = {"ms_per_decode": med, "p90_ms": p90, "window_s": args.window, "etrca_tails": len(tails)}
    med, p90 = median_ms(tdca_hybrid, args.repeats)
    results["tdca+fbcca"] = {"ms_per_decode": med, "p90_ms": p90, "window_s": args.window, "tdca_tails": len(tails)}
    results["synthesis"] = {"ms_per_s_of_signal": synth_ms, "p90_ms": synth_p90, "realtime_factor": 1000.0 / synth_ms}
    results["filter_bank"] = {"ms_per_s_of_signal": filter_ms, "p90_ms": filter_p90}

    print(f"SSVEP decode cost, {args.window:.1f} s window, 8 channels, 4 classes, one thread (median / p90 ms)")
    for name in [*decoders, "etrca+fbcca", "tdca+fbcca"]:
        r = results[name]
        print(
            f"  {name:<11}{r['ms_per_decode']:8.3f}{r['p90_ms']:8.3f}   target <= 2 ms: {'ok' if r['ms_per_decode'] <= 2.0 else 'MISSED'}"
        )
    print(f"EEG synthesis: {synth_ms:.2f} ms per second of signal ({1000.0 / synth_ms:.0f}x real time)")
    print(f"filter bank (notch + 5 sub-bands, streamed): {filter_ms:.2f} ms per second of signal")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(results, indent=1))
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
