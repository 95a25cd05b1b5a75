"""A calibration block over the wire: ``surrogate cue-block`` cues, ``surrogate cue-follower`` looks,
``surrogate eeg`` synthesises, ``surrogate record`` records, all real processes on a real router;
``surrogate ssvep calibrate --from FILE`` fits TDCA from the recording. The model classifies a
held-out session of the same subject about as well as the in-process calibration of the same size."""

from __future__ import annotations

import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO, surrogate_command

from schemas.base import Message
from schemas.bci import CalibrationCue
from schemas.robot import Clock
from services.bus import open_bus
from services.config import BusConfig
from services.eeg.session import Trial, synthesize_session
from services.eeg.stimuli import StimulusTiming
from services.eeg.subject import SubjectModel
from services.eeg.synthesizer import EegSynthesizer
from services.ssvep.calibration import CalibrationConfig, calibrate
from services.ssvep.filterbank import FilterBankDesign, filter_continuous
from services.ssvep.model_file import load_model
from services.ssvep.templates import PhaseLockedTemplates
from services.subscription import Received

SUBJECT = 4
FREQS = (6.0, 8.0, 9.0, 10.0)
TRIALS_PER_CLASS = 3
PACE = 6.0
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


@pytest.mark.slow
def test_a_recorded_cue_block_calibrates_tdca_like_the_in_process_block(
    router: BusConfig, bus_env: dict[str, str], tmp_path: Path
) -> None:
    recording = tmp_path / "calibration.mcap"
    commands = {
        "record": ["record", "--out", str(recording)],
        "eeg": ["eeg", "--subject-seed", str(SUBJECT), "--session-seed", "7000004"],
        "ui": ["cue-block", "--seed", "3", "--trials-per-class", str(TRIALS_PER_CLASS), "--rest-before-s", "5"],
        "user": ["cue-follower", "--seed", "3"],
    }
    logs = {name: (tmp_path / f"{name}.log").open("w") for name in commands}
    procs = {
        name: subprocess.Popen(
            surrogate_command(*args), cwd=REPO, env=bus_env, stdout=logs[name], stderr=subprocess.STDOUT
        )
        for name, args in commands.items()
    }
    bus = open_bus(router)
    cues: list[CalibrationCue] = []

    def keep(item: Received[Message]) -> None:
        assert isinstance(item.message, CalibrationCue)
        cues.append(item.message)

    sub = bus.subscribe("ui/cue", callback=keep)
    clock_pub, stop = bus.publisher("sim/clock"), threading.Event()

    def run_clock() -> None:
        now = 1_000_000_000
        while not stop.is_set():
            now += 10_000_000
            clock_pub.publish(Clock(header=clock_pub.header(now), real_time_factor=PACE))
            time.sleep(0.01 / PACE)

    clock = threading.Thread(target=run_clock, daemon=True)
    try:
        deadline = time.monotonic() + 40
        while not {"recorder", "eeg", "ui", "user"} <= bus.alive_services():
            assert time.monotonic() < deadline, f"services did not come up: {bus.alive_services()}"
            time.sleep(0.1)
        time.sleep(1.0)  # the recorder's subscriptions
        clock.start()
        n_trials = len(FREQS) * TRIALS_PER_CLASS
        deadline = time.monotonic() + 120
        while not any(c.trial == n_trials for c in cues):
            assert time.monotonic() < deadline, f"the block did not end: {len(cues)} cues"
            assert all(p.poll() is None for p in procs.values()), "a service died"
            time.sleep(0.2)
        time.sleep(0.5)
    finally:
        stop.set()
        sub.close()
        bus.close()
        for name in ("ui", "user", "eeg", "record"):
            procs[name].terminate()
            try:
                procs[name].wait(timeout=15)
            except subprocess.TimeoutExpired:
                procs[name].kill()
        for f in logs.values():
            f.close()
    assert sum(1 for c in cues if c.stimulus_id) == n_trials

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
    assert f"{n_trials} trials" in done.stdout, done.stdout
    wire_model, provenance = load_model(model_path, FREQS, 256.0, ("PO7", "PO3", "POz", "PO4", "PO8", "O1", "Oz", "O2"))
    assert provenance["trials"] == n_trials

    in_process = calibrate(
        SUBJECT, CalibrationConfig(method="tdca", trials_per_class=TRIALS_PER_CLASS, window_s=WINDOW_S)
    )
    wire, local = held_out_accuracy(wire_model), held_out_accuracy(in_process)
    print(f"held-out accuracy: over the wire {wire:.3f}, in-process {local:.3f}")
    assert wire >= 0.75, f"over the wire {wire:.3f}, in-process {local:.3f}"
    assert wire >= local - 0.125, f"over the wire {wire:.3f}, in-process {local:.3f}"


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
