"""A calibration block over the wire: ``surrogate cue-block`` cues, ``surrogate cue-follower`` looks,
the EEG comes from the live source, ``surrogate record`` records, all real processes on a real
router; ``surrogate ssvep calibrate --from FILE`` fits TDCA from the recording. Sources: the
synthesizer on the bus, and the synthesizer in another namespace streamed out by ``surrogate
lsl-out`` and in again by ``surrogate eeg --source lsl`` (the path of a real amplifier). Each model
classifies a held-out session of the same subject about as well as the in-process calibration of
the same size."""

from __future__ import annotations

import subprocess
from pathlib import Path

import lsl_loopback  # noqa: F401  (LSLAPICFG for the LSL processes)
import numpy as np
import pytest
from conftest import REPO, surrogate_command
from cue_block_run import CueBlock, record_cue_block

from services.config import BusConfig
from services.eeg.session import Trial, synthesize_session
from services.eeg.stimuli import StimulusTiming
from services.eeg.subject import SubjectModel
from services.eeg.synthesizer import EegSynthesizer
from services.ssvep.calibration import CalibrationConfig, calibrate
from services.ssvep.filterbank import FilterBankDesign, filter_continuous
from services.ssvep.model_file import load_model
from services.ssvep.templates import PhaseLockedTemplates

SUBJECT = 4
FREQS = (6.0, 8.0, 9.0, 10.0)
CHANNELS = ("PO7", "PO3", "POz", "PO4", "PO8", "O1", "Oz", "O2")
TRIALS_PER_CLASS = 3
N_TRIALS = len(FREQS) * TRIALS_PER_CLASS
PACE = 12.0  # sim s per wall s of the block: the synthesizer, cue-block and the recorder run on sim time
WINDOW_S = 2.0


def held_out_accuracy(model: PhaseLockedTemplates, seed: int = 11, per_class: int = 8) -> float:
    """Fraction of 2 s windows (0.6 s after gaze onset) of a fresh session classified right."""
    fs = 256.0
    rng = np.random.default_rng(seed)
    synth = EegSynthesizer(SubjectModel.sample(SUBJECT, "typical"), session_seed=9_000 + seed, sample_rate_hz=fs)
    stimuli = tuple(StimulusTiming(f"s{k}", f, float(rng.uniform(0, 1 / f))) for k, f in enumerate(FREQS))
    order = rng.permutation(np.repeat(np.arange(len(FREQS)), per_class))
    trials = [Trial(int(k), 5.0 + 4.5 * i, 3.0) for i, k in enumerate(order)]
    rec = synthesize_session(synth, stimuli, trials, end_s=5.0 + 4.5 * len(order) + 1.0)
    filtered = filter_continuous(rec.data, FilterBankDesign(sample_rate_hz=fs))
    n = round(WINDOW_S * fs)
    starts = [rec.sample_at(t.onset_s + 0.6) for t in trials]
    X = np.stack([filtered[:, :, i : i + n] for i in starts])
    phases = np.array([[s.phase_rad(rec.start_time_s + i / fs) for s in stimuli] for i in starts])
    return float(np.mean(model.predict(X, phases) == order))


@pytest.fixture(scope="module")
def in_process_accuracy() -> float:
    cfg = CalibrationConfig(method="tdca", trials_per_class=TRIALS_PER_CLASS, window_s=WINDOW_S)
    return held_out_accuracy(calibrate(SUBJECT, cfg))


def record_block(router: BusConfig, bus_env: dict[str, str], tmp_path: Path, via_lsl: bool) -> tuple[Path, list[float]]:
    """Run the block; returns the recording and, via LSL, the sim-time error of the EEG stamps [s]."""
    block = CueBlock(SUBJECT, 3, TRIALS_PER_CLASS, via_lsl=via_lsl, pace=PACE, rest_before_s=5.0, start_timeout_s=40)
    run = record_cue_block(block, router, bus_env, tmp_path, tmp_path / "calibration.mcap")
    assert sum(1 for c in run.cues if c.stimulus_id) == N_TRIALS
    return run.recording, run.stamp_errors_s()


def fit(recording: Path, tmp_path: Path) -> PhaseLockedTemplates:
    model_path = tmp_path / "tdca.npz"
    done = subprocess.run(
        surrogate_command(
            "ssvep",
            "calibrate",
            "--from",
            str(recording),
            "--method",
            "tdca",
            "--window-s",
            str(WINDOW_S),
            "--out",
            str(model_path),
        ),
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert f"{N_TRIALS} trials" in done.stdout, done.stdout
    model, provenance = load_model(model_path, FREQS, 256.0, CHANNELS)
    assert provenance["trials"] == N_TRIALS
    return model


@pytest.mark.slow
@pytest.mark.parametrize("source", ["bus", "lsl"])
def test_a_recorded_cue_block_calibrates_tdca_like_the_in_process_block(
    router: BusConfig, bus_env: dict[str, str], tmp_path: Path, in_process_accuracy: float, source: str
) -> None:
    recording, stamp_errors = record_block(router, bus_env, tmp_path, via_lsl=source == "lsl")
    if source == "lsl":
        assert len(stamp_errors) > 500, "the EEG did not come through LSL"
        print(
            f"EEG stamps through LSL minus at the source: median {1e3 * np.median(stamp_errors):.1f} ms, "
            f"spread {1e3 * np.ptp(stamp_errors):.3f} ms"
        )
        assert np.max(np.abs(stamp_errors)) < 1e-3, "the LSL path misplaces the EEG on sim time"
    wire = held_out_accuracy(fit(recording, tmp_path))
    print(f"held-out accuracy ({source}): over the wire {wire:.3f}, in-process {in_process_accuracy:.3f}")
    assert wire >= 0.75, f"over the wire {wire:.3f}, in-process {in_process_accuracy:.3f}"
    assert wire >= in_process_accuracy - 0.125, f"over the wire {wire:.3f}, in-process {in_process_accuracy:.3f}"


def test_calibrate_from_a_recording_without_cues_is_a_clear_error(tmp_path: Path) -> None:
    from services.recorder.writer import McapRecording

    empty = tmp_path / "none.mcap"
    McapRecording(empty, "surrogate", {}).close()
    done = subprocess.run(
        surrogate_command("ssvep", "calibrate", "--from", str(empty), "--out", str(tmp_path / "m.npz")),
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2 and "holds no bci/eeg messages" in done.stderr, done.stderr
