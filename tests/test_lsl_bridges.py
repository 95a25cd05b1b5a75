"""LSL in across real processes, a real Zenoh router and real liblsl on loopback (LSL out:
``tests/test_lsl_out.py``).
 our synthetic EEG, resampled to 500 Hz, its channels shuffled and two extra ones added,
streamed by an LSL outlet into ``surrogate eeg --source lsl``, drives ``surrogate ssvep`` to the
same intents (within one command) as the same EEG published straight on ``bci/eeg``; a stalled
outlet is a gap (a jump in ``first_sample``), not a crash; a missing channel is a clear error.
"""

from __future__ import annotations

import itertools
import subprocess
import time
from pathlib import Path

import lsl_loopback  # noqa: F401  (LSLAPICFG before liblsl starts)
import numpy as np
import pylsl
import pytest
from conftest import REPO, surrogate_command
from scipy.signal import resample_poly

from schemas.base import Header, Message
from schemas.bci import EegChunk, Intent, Stimulus, StimulusSet
from schemas.robot import Clock
from services.bus import open_bus
from services.config import BusConfig
from services.eeg.montage import CHANNEL_NAMES
from services.eeg.session import Trial, synthesize_session
from services.eeg.stimuli import timings_from_set
from services.eeg.subject import SubjectModel
from services.eeg.synthesizer import EegSynthesizer
from services.subscription import Received

FS = 256.0
DEVICE_FS = 500.0
T0_NS = 2_000_000_000
PACE = 8.0  # times real time
FREQS = {"can": 6.0, "left": 8.0, "right": 9.0, "stop": 10.0}
KINDS = {"can": "object", "left": "direction", "right": "direction", "stop": "stop"}
DEVICE_ORDER = ["Oz", "EOG", "PO8", "O2", "PO3", "TRIG", "PO7", "POz", "O1", "PO4"]
REST_S, ATTEND_S, BETWEEN_S = 16.0, 4.0, 2.0
ORDER = [2, 0, 3, 1, 1, 3, 0, 2]


def offer(stamp_ns: int = T0_NS) -> StimulusSet:
    return StimulusSet(
        header=Header(stamp_ns=stamp_ns),
        set_id=1,
        stimuli=[
            Stimulus(id=k, frequency_hz=f, phase_rad=0.4 * i, kind=KINDS[k], target=k)  # type: ignore[arg-type]
            for i, (k, f) in enumerate(FREQS.items())
        ],
    )


@pytest.fixture(scope="module")
def session() -> np.ndarray:
    """66 s of subject 4's EEG at 256 Hz, (8, n) [µV]: 16 s rest, then 8 cued 4 s gazes 2 s apart."""
    t0 = T0_NS * 1e-9
    synth = EegSynthesizer(SubjectModel.sample(4, "typical"), session_seed=1, sample_rate_hz=FS, start_time_s=t0)
    trials = [Trial(k, t0 + REST_S + i * (ATTEND_S + BETWEEN_S), ATTEND_S) for i, k in enumerate(ORDER)]
    end = t0 + REST_S + len(ORDER) * (ATTEND_S + BETWEEN_S)
    return synthesize_session(synth, timings_from_set(offer()), trials, end).data


def start(args: list[str], env: dict[str, str], log: Path) -> tuple[subprocess.Popen, object]:
    out = log.open("w")
    return subprocess.Popen(surrogate_command(*args), cwd=REPO, env=env, stdout=out, stderr=subprocess.STDOUT), out


def stop_all(procs: list[tuple[subprocess.Popen, object]]) -> None:
    for proc, _ in procs:
        proc.terminate()
    for proc, out in procs:
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        out.close()  # type: ignore[attr-defined]


class Listener:
    """What the test hears on the bus: intents, scores, EEG chunks."""

    def __init__(self, bus) -> None:
        self.intents: list[Intent] = []
        self.chunks: list[EegChunk] = []
        self.scores = 0

        def keep(item: Received[Message]) -> None:
            msg = item.message
            if isinstance(msg, Intent):
                self.intents.append(msg)
            elif isinstance(msg, EegChunk):
                self.chunks.append(msg)
            else:
                self.scores += 1

        self.subs = [bus.subscribe(k, callback=keep) for k in ("bci/intent", "bci/eeg", "bci/scores")]

    def close(self) -> None:
        for sub in self.subs:
            sub.close()


def wait_alive(bus, names: set[str], procs, timeout: float = 40.0) -> None:
    deadline = time.monotonic() + timeout
    while not names <= bus.alive_services():
        assert all(p.poll() is None for p, _ in procs), "a service exited while starting"
        assert time.monotonic() < deadline, f"{names - bus.alive_services()} did not come up"
        time.sleep(0.1)


def wait_quiet(listener: Listener, settle_s: float = 2.0, timeout: float = 60.0) -> None:
    """Until the decoder has published no score for ``settle_s`` (it has decoded all it got)."""
    deadline, last, since = time.monotonic() + timeout, -1, time.monotonic()
    while time.monotonic() < deadline:
        if listener.scores != last:
            last, since = listener.scores, time.monotonic()
        elif time.monotonic() - since > settle_s:
            return
        time.sleep(0.1)
    raise AssertionError("the decoder never went quiet")


def relative_intents(intents: list[Intent], t0_ns: int) -> list[tuple[str, float]]:
    return [(i.stimulus_id, (i.header.stamp_ns - t0_ns) * 1e-9) for i in intents]


def unmatched(a: list[tuple[str, float]], b: list[tuple[str, float]], tolerance_s: float = 0.3) -> int:
    """Commands of either run with no command of the same stimulus within ``tolerance_s`` in the other."""
    left = list(b)
    missing = 0
    for sid, t in a:
        match = next((x for x in left if x[0] == sid and abs(x[1] - t) <= tolerance_s), None)
        if match is None:
            missing += 1
        else:
            left.remove(match)
    return missing + len(left)


def lsl_outlet(name: str, labels: list[str]) -> pylsl.StreamOutlet:
    info = pylsl.StreamInfo(name, "EEG", len(labels), DEVICE_FS, pylsl.cf_float32, name)
    info.set_channel_labels(labels)
    info.set_channel_units(["microvolts"] * len(labels))
    return pylsl.StreamOutlet(info)


def device_stream(session: np.ndarray) -> np.ndarray:
    """The session as the amplifier streams it: 500 Hz, 10 channels in DEVICE_ORDER, (n, 10) [µV]."""
    at_500 = resample_poly(session, 125, 64, axis=1)
    rng = np.random.default_rng(9)
    rows = []
    for label in DEVICE_ORDER:
        if label == "EOG":
            rows.append(40 * rng.standard_normal(at_500.shape[1]))
        elif label == "TRIG":
            rows.append(np.zeros(at_500.shape[1]))
        else:
            rows.append(at_500[CHANNEL_NAMES.index(label)])
    return np.ascontiguousarray(np.stack(rows).T, dtype=np.float32)


@pytest.mark.slow
def test_lsl_stream_drives_ssvep_like_the_bus_and_a_stall_is_a_gap(
    router: BusConfig, bus_env: dict[str, str], tmp_path: Path, session: np.ndarray
) -> None:
    bus = open_bus(router)
    clock_pub, stimuli_pub, eeg_pub = bus.publisher("sim/clock"), bus.publisher("ui/stimuli"), bus.publisher("bci/eeg")
    now = {"ns": T0_NS - 500_000_000}

    def tick(to_ns: int) -> None:
        now["ns"] = max(now["ns"], to_ns)
        clock_pub.publish(Clock(header=clock_pub.header(now["ns"]), real_time_factor=PACE))

    def show_offer() -> None:
        msg = offer()
        stimuli_pub.publish(msg.model_copy(update={"header": stimuli_pub.header(T0_NS)}))

    ssvep_args = ["ssvep", "--rest-calibration-s", "15"]
    runs: dict[str, list[tuple[str, float]]] = {}
    try:
        # 1. bus-fed: the test publishes the session's chunks on bci/eeg
        procs = [start(ssvep_args, bus_env, tmp_path / "ssvep_bus.log")]
        listener = Listener(bus)
        try:
            wait_alive(bus, {"ssvep"}, procs)
            tick(now["ns"])
            show_offer()
            for seq, first in enumerate(range(0, session.shape[1] - 31, 32)):
                stamp = T0_NS + round(first * 1e9 / FS)
                eeg_pub.publish(
                    EegChunk(
                        header=eeg_pub.header(stamp, frame_id="eeg_cap"),
                        sample_rate_hz=FS,
                        channel_names=list(CHANNEL_NAMES),
                        first_sample=first,
                        data=np.round(session[:, first : first + 32], 3).tolist(),
                    )
                )
                tick(stamp + 125_000_000)
                if seq % 8 == 0:
                    show_offer()  # as the ui re-sends once a second: no-op
                time.sleep(0.125 / PACE)
            wait_quiet(listener)
            runs["bus"] = relative_intents(listener.intents, T0_NS)
        finally:
            listener.close()
            stop_all(procs)

        # 2. the same EEG through an LSL outlet at 500 Hz, shuffled, two extra channels
        now["ns"] = T0_NS - 500_000_000
        device = device_stream(session)
        outlet = lsl_outlet("test-amp", DEVICE_ORDER)
        procs = [
            start(["eeg", "--source", "lsl", "--stream", "test-amp"], bus_env, tmp_path / "eeg_lsl.log"),
            start(ssvep_args, bus_env, tmp_path / "ssvep_lsl.log"),
        ]
        listener = Listener(bus)
        try:
            wait_alive(bus, {"eeg", "ssvep"}, procs)
            tick(now["ns"])
            show_offer()
            lsl_t0 = pylsl.local_clock()
            per_push = 64  # samples at 500 Hz, 0.128 s
            pushed = 0

            def push(block: np.ndarray, stamp0: float) -> None:
                outlet.push_chunk(np.ascontiguousarray(block), (stamp0 + np.arange(len(block)) / DEVICE_FS).tolist())

            for seq, first in enumerate(range(0, device.shape[0], per_push)):
                block = device[first : first + per_push]
                push(block, lsl_t0 + first / DEVICE_FS)
                pushed = first + len(block)
                time.sleep(per_push / DEVICE_FS / PACE)
                tick(T0_NS + round(pushed * 1e9 / DEVICE_FS))
                if seq % 8 == 0:
                    show_offer()
            # the amplifier stalls: 4 s of wall time without samples (the log says so after 2 s), the clock runs on
            stall_end = time.monotonic() + 4.0
            while time.monotonic() < stall_end:
                tick(now["ns"] + 100_000_000)
                time.sleep(0.1)
            wait_quiet(listener)
            assert listener.chunks and listener.chunks[0].first_sample == 0, "no EEG from the LSL source"
            eeg_t0 = listener.chunks[0].header.stamp_ns
            runs["lsl"] = relative_intents(listener.intents, eeg_t0)
            before_stall = listener.chunks[-1].first_sample + len(listener.chunks[-1].data[0])
            # ...and resumes 2 s later in LSL time with 2 s of samples
            resume_at = lsl_t0 + pushed / DEVICE_FS + 2.0
            tail = device[: int(2 * DEVICE_FS)]
            for first in range(0, len(tail), per_push):
                push(tail[first : first + per_push], resume_at + first / DEVICE_FS)
                time.sleep(per_push / DEVICE_FS / PACE)
                tick(now["ns"] + round(per_push * 1e9 / DEVICE_FS))
            deadline = time.monotonic() + 20
            while listener.chunks[-1].first_sample < before_stall + 256 and time.monotonic() < deadline:
                tick(now["ns"] + 20_000_000)
                time.sleep(0.02)
            assert all(p.poll() is None for p, _ in procs), "a service died"
        finally:
            listener.close()
            stop_all(procs)
    finally:
        bus.close()

    bus_run, lsl_run = runs["bus"], runs["lsl"]
    print(f"intents (stimulus, s after the first EEG sample)\nbus-fed {bus_run}\nLSL-fed {lsl_run}")
    assert len(bus_run) >= 4, f"the bus-fed decoder chose too little to compare: {bus_run}"
    assert unmatched(bus_run, lsl_run) <= 1, f"bus-fed {bus_run}\nLSL-fed {lsl_run}"

    firsts = [c.first_sample for c in listener.chunks]
    jumps = [(a, b) for a, b in itertools.pairwise(firsts) if b - a > 64]
    assert len(jumps) == 1, f"expected one gap in first_sample, got {jumps}"
    resumed = jumps[0][1]
    expected = round((pushed / DEVICE_FS + 2.0) * FS)  # 2 s after the last sample before the stall
    assert abs(resumed - expected) <= 2, (resumed, expected)
    eeg_log, ssvep_log = (tmp_path / "eeg_lsl.log").read_text(), (tmp_path / "ssvep_lsl.log").read_text()
    assert "gap in LSL stream 'test-amp'" in eeg_log and "no samples for" in eeg_log
    assert "gap in the EEG stream" in ssvep_log
    assert "Traceback" not in eeg_log + ssvep_log


def test_missing_channel_is_a_clear_error(router: BusConfig, bus_env: dict[str, str]) -> None:
    outlet = lsl_outlet("test-amp-no-o2", [c for c in DEVICE_ORDER if c != "O2"])
    done = subprocess.run(
        surrogate_command("eeg", "--source", "lsl", "--stream", "test-amp-no-o2"),
        cwd=REPO,
        env=bus_env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    del outlet
    assert done.returncode == 2, done.stdout + done.stderr
    text = done.stdout + done.stderr
    assert "LSL stream 'test-amp-no-o2' lacks channels ['O2']" in text
    assert "Traceback" not in text
