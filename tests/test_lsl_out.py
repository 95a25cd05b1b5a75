"""``surrogate lsl-out`` across a real router and real liblsl on loopback: an LSL inlet resolves its
streams by name and type and receives every EEG sample in order, with LSL timestamps = sim time +
the one offset the streams describe, and every intent as a JSON marker."""

from __future__ import annotations

import json
import time
from pathlib import Path

import lsl_loopback  # noqa: F401  (LSLAPICFG before liblsl starts)
import numpy as np
import pylsl
import pytest
from test_lsl_bridges import CHANNEL_NAMES, FREQS, FS, KINDS, T0_NS, offer, start, stop_all

from schemas.bci import EegChunk, Intent
from schemas.robot import Clock
from services.bus import open_bus
from services.config import BusConfig


@pytest.mark.slow
def test_lsl_out_streams_every_sample_and_intent_on_sim_time(
    router: BusConfig, bus_env: dict[str, str], tmp_path: Path
) -> None:
    procs = [start(["lsl-out", "--name-prefix", "test-out"], bus_env, tmp_path / "lsl_out.log")]
    bus = open_bus(router)
    try:
        clock = bus.publisher("sim/clock")
        deadline = time.monotonic() + 40
        while "lsl_out" not in bus.alive_services():  # it creates its streams once the sim clock runs
            assert time.monotonic() < deadline and procs[0][0].poll() is None, "lsl-out did not come up"
            clock.publish(Clock(header=clock.header(T0_NS), real_time_factor=1.0))
            time.sleep(0.2)
        eeg_info = pylsl.resolve_byprop("name", "test-out-eeg", timeout=10)
        markers = {i.name(): i for i in pylsl.resolve_byprop("type", "Markers", minimum=3, timeout=10)}
        assert len(eeg_info) == 1 and eeg_info[0].type() == "EEG"
        assert {"test-out-stimuli", "test-out-attention", "test-out-intent"} <= set(markers)
        eeg_inlet = pylsl.StreamInlet(eeg_info[0])
        full = eeg_inlet.info(timeout=10)  # a resolved info lacks the description
        assert full.get_channel_labels() == list(CHANNEL_NAMES)
        assert set(full.get_channel_units()) == {"microvolts"} and full.nominal_srate() == FS
        described_offset = float(full.desc().child("surrogate").child_value("lsl_minus_sim_s"))
        intent_inlet = pylsl.StreamInlet(markers["test-out-intent"])
        stimuli_inlet = pylsl.StreamInlet(markers["test-out-stimuli"])
        for inlet in (eeg_inlet, intent_inlet, stimuli_inlet):
            inlet.open_stream(timeout=10)
        time.sleep(0.5)

        rng = np.random.default_rng(2)
        n_chunks = 60
        data = np.round(rng.normal(0, 20, (8, 32 * n_chunks)), 3)
        eeg_pub, intent_pub, stimuli_pub = (
            bus.publisher("bci/eeg"),
            bus.publisher("bci/intent"),
            bus.publisher("ui/stimuli"),
        )
        stimuli_pub.publish(offer().model_copy(update={"header": stimuli_pub.header(T0_NS)}))
        shuffled = list(reversed(CHANNEL_NAMES))  # another order on the bus: put back by label
        sent_intents = []
        for k in range(n_chunks):
            stamp = T0_NS + round(k * 32 * 1e9 / FS)
            rows = [CHANNEL_NAMES.index(c) for c in shuffled]
            eeg_pub.publish(
                EegChunk(
                    header=eeg_pub.header(stamp),
                    sample_rate_hz=FS,
                    channel_names=shuffled,
                    first_sample=32 * k,
                    data=data[rows, 32 * k : 32 * (k + 1)].tolist(),
                )
            )
            if k % 10 == 5:
                sid = list(FREQS)[k % 4]
                intent = Intent(
                    header=intent_pub.header(stamp + 62_500_000),
                    set_id=1,
                    stimulus_id=sid,
                    frequency_hz=FREQS[sid],
                    kind=KINDS[sid],
                    target=sid,
                    confidence=6.0,
                    decoder="fbcca",
                )  # type: ignore[arg-type]
                intent_pub.publish(intent)
                sent_intents.append(intent)
            time.sleep(0.005)
        bad = EegChunk(
            header=eeg_pub.header(T0_NS), sample_rate_hz=FS, channel_names=["Cz"], first_sample=0, data=[[1.0]]
        )
        eeg_pub.publish(bad)

        samples, stamps = [], []
        deadline = time.monotonic() + 20
        while len(stamps) < data.shape[1] and time.monotonic() < deadline:
            chunk, ts = eeg_inlet.pull_chunk(timeout=0.2)
            samples += chunk
            stamps += ts
        got_markers, marker_ts = [], []
        while len(got_markers) < len(sent_intents) and time.monotonic() < deadline:
            sample, ts = intent_inlet.pull_sample(timeout=0.2)
            if sample is not None:
                got_markers.append(json.loads(sample[0]))
                marker_ts.append(ts)
        offer_marker, offer_ts = stimuli_inlet.pull_sample(timeout=5)
        assert procs[0][0].poll() is None, "lsl-out died"
    finally:
        bus.close()
        stop_all(procs)

    assert len(stamps) == data.shape[1], f"{len(stamps)} of {data.shape[1]} samples"
    np.testing.assert_allclose(np.array(samples).T, data, atol=1e-4)  # every sample, in order (float32)
    sim_s = T0_NS * 1e-9 + np.arange(data.shape[1]) / FS
    offset = np.array(stamps) - sim_s
    assert np.ptp(offset) < 1e-6, "LSL timestamps are not sim time plus one constant"
    assert offset[0] == pytest.approx(described_offset, abs=1e-6), "the described offset is not the one used"
    assert [m["stimulus_id"] for m in got_markers] == [i.stimulus_id for i in sent_intents]
    assert [m["header"]["stamp_ns"] for m in got_markers] == [i.header.stamp_ns for i in sent_intents]
    marker_offset = np.array(marker_ts) - np.array([i.header.stamp_ns * 1e-9 for i in sent_intents])
    assert np.allclose(marker_offset, offset[0], atol=1e-6), "markers and EEG disagree on the time mapping"
    assert offer_marker is not None and json.loads(offer_marker[0])["set_id"] == 1
    assert offer_ts - T0_NS * 1e-9 == pytest.approx(offset[0], abs=1e-6)
    log = (tmp_path / "lsl_out.log").read_text()
    assert "channels ['Cz']" in log and "dropped" in log and "Traceback" not in log
