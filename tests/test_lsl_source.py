"""The LSL side of ``surrogate eeg --source lsl`` in one process, with a real liblsl outlet: the
streaming resampler equals ``resample_poly``, channels are picked by label from a stream with
another order and extra channels (a missing one is a clear error), and a stalled outlet is a gap."""

from __future__ import annotations

import time

import lsl_loopback  # noqa: F401  (LSLAPICFG before liblsl starts)
import numpy as np
import pylsl
import pytest
from scipy.signal import resample_poly

from services.eeg.montage import CHANNEL_NAMES
from services.lsl.channels import ChannelSelectionError, microvolt_factors, pick_channels
from services.lsl.inlet_source import LslEegSource
from services.lsl.resample import StreamingResampler

DEVICE_ORDER = ["Oz", "EOG", "PO8", "O2", "PO3", "TRIG", "PO7", "POz", "O1", "PO4"]  # 10 channels, shuffled


@pytest.mark.parametrize(("rate_in", "up", "down"), [(500.0, 64, 125), (250.0, 128, 125), (512.0, 1, 2)])
def test_streaming_resampler_equals_resample_poly_whatever_the_chunks(rate_in: float, up: int, down: int) -> None:
    rng = np.random.default_rng(3)
    x = rng.normal(size=(3, 4000))
    resampler = StreamingResampler(rate_in, 256.0, 3)
    assert (resampler.up, resampler.down) == (up, down)
    out, i = [], 0
    while i < x.shape[1]:
        n = int(rng.integers(1, 90))
        out.append(resampler.push(x[:, i : i + n]))
        i += n
    got = np.concatenate(out, axis=1)
    reference = resample_poly(x, up, down, axis=1)
    lag = int(np.ceil(resampler.delay_s_at_input * up / down)) + 1  # outputs still waiting for input
    assert got.shape[1] >= reference.shape[1] - lag
    np.testing.assert_allclose(got, reference[:, : got.shape[1]], atol=1e-12)


def test_same_rate_passes_through() -> None:
    x = np.arange(12.0).reshape(2, 6)
    assert np.array_equal(StreamingResampler(256.0, 256.0, 2).push(x), x)


def test_channels_picked_by_label_and_a_missing_one_named() -> None:
    columns = pick_channels([c.lower() for c in DEVICE_ORDER], CHANNEL_NAMES)
    assert [DEVICE_ORDER[c] for c in columns] == list(CHANNEL_NAMES)
    with pytest.raises(ChannelSelectionError, match=r"lacks channels \['O2'\]") as err:
        pick_channels([c for c in DEVICE_ORDER if c != "O2"], CHANNEL_NAMES, "LSL stream 'amp'")
    assert "'amp'" in str(err.value) and "TRIG" in str(err.value)
    assert microvolt_factors(["volts", None, "uV"], np.array([0, 1, 2])).tolist() == [1e6, 1.0, 1.0]
    with pytest.raises(ChannelSelectionError, match="unit 'furlongs'"):
        microvolt_factors(["furlongs"], np.array([0]))


def _outlet(name: str, labels: list[str], rate: float = 500.0, unit: str = "microvolts") -> pylsl.StreamOutlet:
    info = pylsl.StreamInfo(name, "EEG", len(labels), rate, pylsl.cf_float32, name)
    info.set_channel_labels(labels)
    info.set_channel_units([unit] * len(labels))
    return pylsl.StreamOutlet(info)


def _drain(source: LslEegSource, expected_inputs: int, timeout: float = 10.0) -> int:
    taken, deadline = 0, time.monotonic() + timeout
    while taken < expected_inputs and time.monotonic() < deadline:
        taken += source.pull()
        time.sleep(0.01)
    return taken


@pytest.fixture(scope="module")
def device_signal() -> np.ndarray:
    """2 s of 10 device channels at 500 Hz: a distinct sinusoid per channel [µV]."""
    t = np.arange(1000) / 500.0
    return np.stack([10 * np.sin(2 * np.pi * (3 + k) * t + k) for k in range(len(DEVICE_ORDER))])


def test_inlet_source_resamples_the_montage_from_a_shuffled_stream(device_signal: np.ndarray) -> None:
    outlet = _outlet("test-shuffled", DEVICE_ORDER, unit="millivolts")
    source = LslEegSource.open("test-shuffled", CHANNEL_NAMES, 256.0, timeout_s=10.0)
    t0 = pylsl.local_clock()
    for start in range(0, 1000, 50):
        chunk = device_signal[:, start : start + 50].T / 1e3  # the device streams millivolts
        outlet.push_chunk(
            np.ascontiguousarray(chunk, dtype=np.float32), (t0 + np.arange(start, start + 50) / 500).tolist()
        )
    assert _drain(source, 1000) == 1000
    n = source.available()
    data = source.read(n)
    montage_rows = [DEVICE_ORDER.index(c) for c in CHANNEL_NAMES]
    reference = resample_poly(device_signal[montage_rows], 64, 125, axis=1)[:, :n]
    np.testing.assert_allclose(data, reference, atol=1e-3)  # float32 on the wire
    assert source.channel_names == CHANNEL_NAMES and source.sample_rate_hz == 256.0
    assert source.next_sample == n and source.gaps == 0
    assert source.time_of_sample(256) == pytest.approx(t0 + 1.0, abs=1e-3)
    source.close()


def test_missing_channel_is_a_clear_error() -> None:
    _keep = _outlet("test-no-o2", [c for c in DEVICE_ORDER if c != "O2"])
    with pytest.raises(ChannelSelectionError, match=r"LSL stream 'test-no-o2' lacks channels \['O2'\]"):
        LslEegSource.open("test-no-o2", CHANNEL_NAMES, 256.0, timeout_s=10.0)
    del _keep


def test_a_stalled_outlet_is_a_gap(device_signal: np.ndarray) -> None:
    outlet = _outlet("test-stall", DEVICE_ORDER)
    source = LslEegSource.open("test-stall", CHANNEL_NAMES, 256.0, timeout_s=10.0)
    t0 = pylsl.local_clock()

    def push(first: int, stamp0: float) -> None:
        block = np.ascontiguousarray(device_signal[:, :500].T, dtype=np.float32)
        outlet.push_chunk(block, (stamp0 + np.arange(500) / 500).tolist())

    push(0, t0)  # 1 s, then the outlet stalls
    assert _drain(source, 500) == 500
    assert source.pull() == 0 and source.gaps == 0  # nothing arrives: no samples, no error
    push(0, t0 + 3.0)  # resumes 2 s later
    assert _drain(source, 500) == 500
    assert source.gaps == 1 and source.last_gap_s == pytest.approx(2.0, abs=1e-3)
    first_part = source.available()
    assert source.segment_ends()
    source.read(first_part)
    assert source.next_sample == 768  # 3 s after the first sample, at 256 Hz
    assert source.available() > 200
    source.close()
