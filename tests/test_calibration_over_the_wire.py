"""A calibration block over the wire: ``surrogate cue-block`` cues, ``surrogate cue-follower`` looks,
the EEG comes from the live source, ``surrogate record`` records, all real processes on a real
router; ``surrogate ssvep calibrate --from FILE`` fits TDCA from the recording. Sources: the
synthesizer on the bus, and the synthesizer in another namespace streamed out by ``surrogate
lsl-out`` and in again by ``surrogate eeg --source lsl`` (the path of a real amplifier). Each model
classifies a held-out session of the same subject about as well as the in-process calibration of
the same size."""

from __future__ import annotations

import subprocess
import threading
import time
from pathlib import Path

import lsl_loopback  # noqa: F401  (LSLAPICFG for the LSL processes)
import numpy as np
import pytest
from conftest import REPO, surrogate_command

from schemas.base import Message
from schemas.bci import CalibrationCue, EegChunk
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
CHANNELS = ("PO7", "PO3", "POz", "PO4", "PO8", "O1", "Oz", "O2")
TRIALS_PER_CLASS = 3
N_TRIALS = len(FREQS) * TRIALS_PER_CLASS
PACE = 6.0
WINDOW_S = 2.0
AMP = "amp"  # the namespace of the "amplifier" (synthesizer + lsl-out) in the LSL run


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


def _wait_alive(bus, names: set[str], procs: list[subprocess.Popen], timeout: float = 40.0) -> None:
    deadline = time.monotonic() + timeout
    while not names <= bus.alive_services():
        assert all(p.poll() is None for p in procs), "a service exited while starting"
        assert time.monotonic() < deadline, f"{names - bus.alive_services()} did not come up"
        time.sleep(0.1)


def record_block(router: BusConfig, bus_env: dict[str, str], tmp_path: Path, via_lsl: bool) -> tuple[Path, list[float]]:
    """Run the block; returns the recording and, via LSL, the sim-time error of the EEG stamps [s]."""
    recording = tmp_path / "calibration.mcap"
    synth = ["eeg", "--subject-seed", str(SUBJECT), "--session-seed", "7000004"]
    main = {
        "recorder": ["record", "--out", str(recording)],
        "ui": ["cue-block", "--seed", "3", "--trials-per-class", str(TRIALS_PER_CLASS), "--rest-before-s", "5"],
        "user": ["cue-follower", "--seed", "3"],
        "eeg": ["eeg", "--source", "lsl", "--stream", f"{AMP}-eeg"] if via_lsl else synth,
    }
    amp = {"lsl_out": ["lsl-out", "--name-prefix", AMP], "eeg": synth} if via_lsl else {}
    procs: list[subprocess.Popen] = []
    logs = []

    def start(name: str, args: list[str], namespace: str = "") -> None:
        log = (tmp_path / f"{namespace or 'main'}_{name}.log").open("w")
        logs.append(log)
        extra = ["--namespace", namespace] if namespace else []
        procs.append(
            subprocess.Popen(
                surrogate_command(*args, *extra), cwd=REPO, env=bus_env, stdout=log, stderr=subprocess.STDOUT
            )
        )

    bus = open_bus(router)
    amp_bus = open_bus(router.model_copy(update={"namespace": AMP})) if via_lsl else None
    cues: list[CalibrationCue] = []
    chunks: dict[str, dict[int, int]] = {"main": {}, "amp": {}}  # first_sample -> stamp_ns

    def keep_cue(item: Received[Message]) -> None:
        assert isinstance(item.message, CalibrationCue)
        cues.append(item.message)

    def keep_chunk(where: str):  # type: ignore[no-untyped-def]
        def keep(item: Received[Message]) -> None:
            assert isinstance(item.message, EegChunk)
            chunks[where][item.message.first_sample] = item.message.header.stamp_ns

        return keep

    subs = [bus.subscribe("ui/cue", callback=keep_cue), bus.subscribe("bci/eeg", callback=keep_chunk("main"))]
    clocks = [bus.publisher("sim/clock")]
    if amp_bus is not None:  # the amplifier's synthesizer sees what the user sees: relay stimuli and attention
        relays = {key: amp_bus.publisher(key) for key in ("ui/stimuli", "user/attention")}
        for key, pub in relays.items():
            subs.append(bus.subscribe(key, callback=lambda item, pub=pub: pub.publish(item.message)))
        subs.append(amp_bus.subscribe("bci/eeg", callback=keep_chunk("amp")))
        clocks.append(amp_bus.publisher("sim/clock"))
    stop = threading.Event()

    def run_clock() -> None:
        now = 1_000_000_000
        while not stop.is_set():
            now += 10_000_000
            for pub in clocks:
                pub.publish(Clock(header=pub.header(now), real_time_factor=PACE))
            time.sleep(0.01 / PACE)

    try:
        for name, args in amp.items():
            start(name, args, AMP)
        if amp_bus is not None:  # lsl-out creates its streams once the sim clock runs: one reading
            deadline, amp_clock = time.monotonic() + 40, clocks[1]
            while not set(amp) <= amp_bus.alive_services():
                assert time.monotonic() < deadline, f"{set(amp) - amp_bus.alive_services()} did not come up"
                amp_clock.publish(Clock(header=amp_clock.header(1_000_000_000), real_time_factor=PACE))
                time.sleep(0.2)
        for name, args in main.items():
            start(name, args)
        _wait_alive(bus, set(main), procs)
        time.sleep(1.0)  # the recorder's subscriptions
        threading.Thread(target=run_clock, daemon=True).start()
        deadline = time.monotonic() + 150
        while not any(c.trial == N_TRIALS for c in cues):
            assert time.monotonic() < deadline, f"the block did not end: {len(cues)} cues"
            assert all(p.poll() is None for p in procs), "a service died"
            time.sleep(0.2)
        time.sleep(0.5)
    finally:
        stop.set()
        for sub in subs:
            sub.close()
        bus.close()
        if amp_bus is not None:
            amp_bus.close()
        for proc in reversed(procs):  # the recorder last
            proc.terminate()
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                proc.kill()
        for log in logs:
            log.close()
    assert sum(1 for c in cues if c.stimulus_id) == N_TRIALS
    common = sorted(set(chunks["main"]) & set(chunks["amp"]))  # the same samples: the inlet was open first
    errors = [(chunks["main"][k] - chunks["amp"][k]) * 1e-9 for k in common]
    return recording, errors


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
