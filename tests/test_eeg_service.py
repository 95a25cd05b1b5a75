"""The eeg and ssvep service loops on the in-memory bus with a hand-driven sim clock: chunks follow
sim time, samples follow the stimuli and the attention, the decoder turns them into an intent."""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError

from schemas.bci import Attention, EegChunk, Intent, SsvepScores, Stimulus, StimulusSet
from services.clock import ManualClock
from services.eeg.main import EegConfig, EegService
from services.memory_bus import MemoryBus, MemoryNetwork
from services.ssvep.main import SsvepConfig, SsvepService

START_NS = 5_000_000_000


def offer(bus: MemoryBus, stamp_ns: int) -> None:
    pub = bus.publisher("ui/stimuli")
    stimuli = [
        Stimulus(id="can", frequency_hz=6.0, kind="object", target="can"),
        Stimulus(id="left", frequency_hz=8.0, phase_rad=1.0, kind="direction", target="left"),
        Stimulus(id="right", frequency_hz=9.0, kind="direction", target="right"),
        Stimulus(id="stop", frequency_hz=10.0, kind="stop", target="stop"),
    ]
    pub.publish(StimulusSet(header=pub.header(stamp_ns), set_id=1, stimuli=stimuli))


def attend(bus: MemoryBus, stimulus: str, stamp_ns: int) -> None:
    pub = bus.publisher("user/attention")
    pub.publish(Attention(header=pub.header(stamp_ns), set_id=1, stimulus_id=stimulus))


def test_chunks_follow_sim_time_and_are_contiguous() -> None:
    network = MemoryNetwork()
    bus, probe = MemoryBus(network, role="user_standin"), MemoryBus(network)
    chunks = probe.subscribe("bci/eeg")
    clock = ManualClock(START_NS)
    service = EegService(bus, EegConfig(subject_seed=3), clock)  # type: ignore[arg-type]
    offer(bus, START_NS)
    assert service.step() == 0  # the stream starts at the first clock reading
    clock.advance_ns(1_000_000_000)
    assert service.step() == 8
    clock.advance_ns(20_000_000)  # not a whole chunk yet
    assert service.step() == 0
    received = [item.message for item in chunks.drain()]
    assert all(isinstance(m, EegChunk) for m in received)
    firsts = [m.first_sample for m in received]  # type: ignore[union-attr]
    assert firsts == [32 * i for i in range(8)]
    stamps = [m.header.stamp_ns for m in received]
    np.testing.assert_allclose(np.diff(stamps), 125_000_000, atol=1)
    assert stamps[0] == START_NS
    assert [m.header.seq for m in received] == list(range(8))
    assert np.array(received[0].data).shape == (8, 32)  # type: ignore[union-attr]
    service.close()


def test_attention_on_the_bus_becomes_an_intent() -> None:
    network = MemoryNetwork()
    eeg_bus, ssvep_bus, probe = MemoryBus(network, role="user_standin"), MemoryBus(network), MemoryBus(network)
    intents, scores = probe.subscribe("bci/intent"), probe.subscribe("bci/scores", depth=10_000)
    clock = ManualClock(START_NS)
    eeg = EegService(eeg_bus, EegConfig(subject_seed=4, session_seed=1), clock)  # type: ignore[arg-type]
    ssvep = SsvepService(ssvep_bus, SsvepConfig(rest_calibration_s=15.0))
    offer(eeg_bus, START_NS)
    attend(eeg_bus, "", START_NS)
    eeg.step()

    def advance(seconds: float) -> None:
        for _ in range(int(seconds * 8)):
            clock.advance_ns(125_000_000)
            eeg.step()
            for item in ssvep.eeg.drain():
                ssvep.handle(item.message)  # type: ignore[arg-type]

    advance(20.0)
    assert ssvep.decoder.calibrated and not intents.drain()
    gaze_ns = clock.now_ns()
    attend(eeg_bus, "left", gaze_ns)
    advance(5.0)
    got = [item.message for item in intents.drain()]
    assert got and all(isinstance(m, Intent) for m in got)
    assert [m.stimulus_id for m in got] == ["left"]  # type: ignore[union-attr]
    assert got[0].kind == "direction" and got[0].target == "left"  # type: ignore[union-attr]
    assert 0 < got[0].header.stamp_ns - gaze_ns < 5_000_000_000
    last = scores.drain()[-1].message
    assert isinstance(last, SsvepScores) and last.stimulus_ids == ["can", "left", "right", "stop"] and last.normalized
    assert ssvep.problems == 0
    eeg.close()
    ssvep.close()


def test_bad_service_configuration_is_named() -> None:
    with pytest.raises(ValidationError, match="unknown SNR preset 'superb'"):
        EegConfig(preset="superb")
    with pytest.raises(ValidationError, match="unknown online decoder 'trca'"):
        SsvepConfig(decoder="trca")
