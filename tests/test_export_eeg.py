"""``surrogate export eeg``: a recorded session (real MCAP written by the recorder's writer) becomes
an EDF+ file that MNE opens with the right channels, units, rate and events at the right times."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO, surrogate_command

from schemas.base import Header
from schemas.bci import Attention, EegChunk, Intent, Stimulus, StimulusSet
from schemas.registry import key_for
from services.eeg.subject import SubjectModel
from services.eeg.synthesizer import EegSynthesizer
from services.recorder.writer import McapRecording

mne = pytest.importorskip("mne")

FS = 256.0
T0_NS = 3_000_000_000  # sim time of the first EEG sample
GAP = (640, 768)  # samples [640, 768) never arrived (0.5 s)
N_SAMPLES = 1280  # 5 s


def _header(stamp_ns: int, seq: int) -> Header:
    return Header(stamp_ns=stamp_ns, seq=seq)


@pytest.fixture(scope="module")
def session(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, np.ndarray, list[str]]:
    out = tmp_path_factory.mktemp("export") / "session.mcap"
    synth = EegSynthesizer(SubjectModel.sample(2, "typical"), session_seed=5, sample_rate_hz=FS)
    data = synth.read(N_SAMPLES)
    names = list(synth.channel_names)
    rec = McapRecording(out, "surrogate", {})
    wall = 1_765_000_000_000_000_000
    offer = StimulusSet(
        header=_header(T0_NS - 500_000_000, 0),  # before the EEG starts: left out
        set_id=1,
        stimuli=[Stimulus(id="can", frequency_hz=6.0, kind="object", target="can")],
    )
    rec.write(key_for("ui/stimuli"), offer.model_dump_json().encode(), wall)
    offer2 = offer.model_copy(update={"header": _header(T0_NS + 1_000_000_000, 1), "set_id": 2})
    rec.write(key_for("ui/stimuli"), offer2.model_dump_json().encode(), wall + 1)
    rec.write(
        key_for("ui/stimuli"),
        offer2.model_copy(update={"header": _header(T0_NS + 2_000_000_000, 2)}).model_dump_json().encode(),
        wall + 2,
    )  # re-send: no event
    for seq, (stamp_ns, who) in enumerate([(T0_NS + 1_250_000_000, "can"), (T0_NS + 4_000_000_000, "")]):
        att = Attention(header=_header(stamp_ns, seq), set_id=2, stimulus_id=who, frequency_hz=6.0 if who else 0.0)
        rec.write(key_for("user/attention"), att.model_dump_json().encode(), wall + 3 + seq)
    intent = Intent(
        header=_header(T0_NS + 3_500_000_000, 0),
        set_id=2,
        stimulus_id="can",
        frequency_hz=6.0,
        kind="object",
        target="can",
        confidence=7.25,
        decoder="fbcca",
    )
    rec.write(key_for("bci/intent"), intent.model_dump_json().encode(), wall + 5)
    for seq, first in enumerate(range(0, N_SAMPLES, 32)):
        if GAP[0] <= first < GAP[1]:
            continue
        chunk = EegChunk(
            header=_header(T0_NS + round(first * 1e9 / FS), seq),
            sample_rate_hz=FS,
            channel_names=names,
            first_sample=first,
            data=np.round(data[:, first : first + 32], 3).tolist(),
        )
        rec.write(key_for("bci/eeg"), chunk.model_dump_json().encode(), wall + 10 + seq)
    rec.close()
    return out, data, names


def test_export_opens_in_mne_with_channels_units_rate_and_events(session, tmp_path: Path) -> None:
    mcap_path, data, names = session
    edf_path = tmp_path / "session.edf"
    done = subprocess.run(
        surrogate_command("export", "eeg", str(mcap_path), "--out", str(edf_path)),
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert "1 events before the first sample left out" in done.stdout
    raw = mne.io.read_raw_edf(edf_path, preload=True, verbose="error")
    assert raw.ch_names == names
    assert raw.info["sfreq"] == FS
    assert raw._orig_units == dict.fromkeys(names, "µV")
    got = raw.get_data()[:, :N_SAMPLES] * 1e6  # MNE gives volts
    kept = np.r_[0 : GAP[0], GAP[1] : N_SAMPLES]
    step = (np.ptp(data, axis=1) + 2) / 65535  # the 16-bit quantisation step of each channel
    assert np.all(np.abs(got[:, kept] - data[:, kept]) <= step[:, None] + 1e-3)
    assert np.all(np.abs(got[:, GAP[0] : GAP[1]]) <= step[:, None])  # zero, to the quantisation step
    events = {a["description"]: (a["onset"], a["duration"]) for a in raw.annotations}
    assert events["stimuli set 2: can 6 Hz"][0] == pytest.approx(1.0, abs=1e-6)
    assert events["attend can"][0] == pytest.approx(1.25, abs=1e-6)
    assert events["intent can (object can) z 7.2"][0] == pytest.approx(3.5, abs=1e-6)
    assert events["attend none"][0] == pytest.approx(4.0, abs=1e-6)
    assert events["EEG gap"] == (pytest.approx(GAP[0] / FS), pytest.approx((GAP[1] - GAP[0]) / FS))
    assert len(raw.annotations) == 5  # the set before the EEG started and the re-send are not events


def test_export_without_eeg_is_a_clear_error(tmp_path: Path) -> None:
    empty = tmp_path / "empty.mcap"
    McapRecording(empty, "surrogate", {}).close()
    done = subprocess.run(
        surrogate_command("export", "eeg", str(empty), "--out", str(tmp_path / "x.edf")),
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2
    assert "holds no bci/eeg messages" in done.stderr
