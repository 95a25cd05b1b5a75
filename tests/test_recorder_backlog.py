"""The recorder's bounded queue: never over its bound, latest-policy samples dropped before
lossless ones, every drop counted per key, order kept; fsync cadence; drops in the file's summary."""

from __future__ import annotations

import itertools
import random
from collections import Counter
from pathlib import Path

import pytest
from mcap.reader import make_reader

from schemas.registry import key_for
from services.recorder.backlog import ENTRY_OVERHEAD_BYTES, Backlog
from services.recorder.metadata import SUMMARY_NAME
from services.recorder.writer import McapRecording, WriterSettings

NS = "surrogate"
IMAGE = key_for("sim/camera/rgb")  # latest
COMMAND = key_for("cmd/base_velocity")  # lossless
EEG = key_for("bci/eeg")  # lossless


def cost(key: str, size: int) -> int:
    return size + len(key) + ENTRY_OVERHEAD_BYTES


def drain(backlog: Backlog) -> list[tuple[str, int]]:
    out = []
    while (sample := backlog.get_nowait()) is not None:
        out.append((sample.key, sample.receive_ns))
    return out


def test_latest_samples_go_first_and_every_drop_is_counted() -> None:
    backlog = Backlog(max_bytes=cost(IMAGE, 10_000) * 3 + cost(COMMAND, 100) * 200, namespace=NS)
    sent: Counter[str] = Counter()
    for i in range(40):  # 40 images with 5 commands after each, nobody reading
        backlog.put(IMAGE, bytes(10_000), i * 10)
        sent[IMAGE] += 1
        for j in range(5):
            backlog.put(COMMAND, bytes(100), i * 10 + j + 1)
            sent[COMMAND] += 1
        assert backlog.size_bytes <= backlog.max_bytes
    kept = drain(backlog)
    kept_counts = Counter(key for key, _ in kept)
    assert kept_counts[COMMAND] == sent[COMMAND] and backlog.dropped[COMMAND] == 0  # no lossless loss
    assert kept_counts[IMAGE] + backlog.dropped[IMAGE] == sent[IMAGE]  # exact accounting
    assert backlog.dropped[IMAGE] > 0
    kept_images = [t for key, t in kept if key == IMAGE]
    assert kept_images == [370, 380, 390], "the newest images are kept"
    assert backlog.dropped[IMAGE] == 37
    assert [t for _, t in kept] == sorted(t for _, t in kept), "samples leave in arrival order"
    assert backlog.size_bytes == 0 and backlog.received == sum(sent.values())


def test_lossless_samples_are_dropped_only_when_they_alone_fill_the_bound() -> None:
    backlog = Backlog(max_bytes=cost(EEG, 1_000) * 4, namespace=NS)
    assert all(backlog.put(EEG, bytes(1_000), i) for i in range(4))
    assert not backlog.put(IMAGE, bytes(1_000), 4)  # nothing latest to evict: the new one goes
    assert not backlog.put(EEG, bytes(1_000), 5)
    assert backlog.drops_snapshot() == {EEG: 1, IMAGE: 1}
    assert [t for _, t in drain(backlog)] == [0, 1, 2, 3], "what was queued is kept, in order"


def test_a_sample_larger_than_the_bound_is_dropped_and_counted() -> None:
    backlog = Backlog(max_bytes=5_000, namespace=NS)
    backlog.put(IMAGE, bytes(100), 0)
    assert not backlog.put(IMAGE, bytes(6_000), 1)
    assert backlog.dropped[IMAGE] == 2  # the queued one was evicted in vain, and the big one
    assert len(backlog) == 0


def test_unknown_keys_count_as_lossless_and_bad_bounds_are_refused() -> None:
    backlog = Backlog(max_bytes=1_000, namespace=NS)
    assert backlog.policy_of(f"{NS}/no/such/topic").value == "lossless"
    assert backlog.policy_of(IMAGE).value == "latest"
    with pytest.raises(ValueError, match="max_bytes must be > 0, got 0"):
        Backlog(0, NS)


def test_random_traffic_keeps_the_bound_and_the_books() -> None:
    rng = random.Random(7)
    backlog = Backlog(max_bytes=200_000, namespace=NS)
    sent: Counter[str] = Counter()
    taken: Counter[str] = Counter()
    for i in range(5_000):
        key = rng.choice([IMAGE, IMAGE, COMMAND, EEG])
        backlog.put(key, bytes(rng.randint(10, 30_000) if key == IMAGE else rng.randint(10, 300)), i)
        sent[key] += 1
        assert backlog.size_bytes <= backlog.max_bytes
        if rng.random() < 0.7 and (sample := backlog.get_nowait()) is not None:
            taken[sample.key] += 1
    for key, _ in drain(backlog):
        taken[key] += 1
    assert all(taken[key] + backlog.dropped[key] == sent[key] for key in sent)
    assert backlog.dropped[COMMAND] == backlog.dropped[EEG] == 0
    assert backlog.peak_bytes <= backlog.max_bytes


def test_fsync_every_bounds_the_time_between_fsyncs_and_covers_the_close(tmp_path: Path) -> None:
    now = [0.0]
    synced: list[float] = []
    settings = WriterSettings(flush_period_s=0.1, fsync_every_s=1.0)
    rec = McapRecording(
        tmp_path / "run.mcap", NS, {}, settings, monotonic=lambda: now[0], fsync=lambda fd: synced.append(now[0])
    )
    for i in range(50):  # 5 s of traffic, a flush every 0.1 s
        rec.write(COMMAND, b'{"header": {"stamp_ns": 0, "frame_id": "", "seq": 0}}', i)
        now[0] += 0.1
        rec.flush_if_due()
    rec.close()
    gaps = [b - a for a, b in itertools.pairwise(synced)]
    assert len(synced) >= 5 and max(gaps) <= 1.0 + 0.1 + 1e-9
    assert synced[-1] == now[0], "the close (summary, footer) is synced too"
    with pytest.raises(ValueError, match="fsync_every_s must be >= 0 s"):
        WriterSettings(fsync_every_s=-1)
    unsynced: list[float] = []
    off = McapRecording(tmp_path / "off.mcap", NS, {}, WriterSettings(), fsync=lambda fd: unsynced.append(0))
    off.write(COMMAND, b"{}", 0)
    off.flush()
    off.close()
    assert unsynced == []


def test_the_summary_carries_the_drops_per_key(tmp_path: Path) -> None:
    rec = McapRecording(tmp_path / "run.mcap", NS, {})
    rec.counts.dropped.update({IMAGE: 7, COMMAND: 0})
    rec.close()
    with open(tmp_path / "run.mcap", "rb") as stream:
        summary = {m.name: m.metadata for m in make_reader(stream).iter_metadata()}[SUMMARY_NAME]
    assert summary["dropped"] == "7"
    assert summary["dropped_per_key"] == '{"surrogate/cmd/base_velocity": 0, "surrogate/sim/camera/rgb": 7}'
