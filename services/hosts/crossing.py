"""What crossed between two hosts, from two recordings of the same run: one made on the host
that published, one on the host that received.

Per key: the messages each file holds, their header sequence numbers (MCAP ``sequence``) and
receive times (``log_time``). A key is *numbered* when the publishing side's sequence numbers
are consecutive; for those, the messages missing on the receiving side are exactly the
sequence numbers it lacks inside the span both files cover, and a gap in the receiver's own
numbers counts them without the other file (what an operator can see alone).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from mcap.reader import make_reader

SUMMARY_NAME = "surrogate.recording_summary"


@dataclass
class KeyRecord:
    """One key of one recording: ``sequences`` (header seq mod 2^32) and ``log_ns`` (receive
    time [ns since the Unix epoch]), in file order."""

    sequences: list[int] = field(default_factory=list)
    log_ns: list[int] = field(default_factory=list)

    @property
    def count(self) -> int:
        return len(self.sequences)


def read_keys(path: Path) -> dict[str, KeyRecord]:
    """Every key of an MCAP recording with its sequence numbers and receive times."""
    records: dict[str, KeyRecord] = {}
    with path.open("rb") as stream:
        for _, channel, message in make_reader(stream).iter_messages(log_time_order=False):
            record = records.setdefault(channel.topic, KeyRecord())
            record.sequences.append(message.sequence)
            record.log_ns.append(message.log_time)
    return records


def read_summary(path: Path) -> dict[str, str]:
    """The recorder's closing summary (``messages``, ``per_key``, ``dropped``, ...); empty if the
    file was not closed cleanly."""
    with path.open("rb") as stream:
        found = {m.name: dict(m.metadata) for m in make_reader(stream).iter_metadata()}
    return found.get(SUMMARY_NAME, {})


def is_numbered(sequences: Iterable[int]) -> bool:
    """Sequence numbers that count up by one (at least two messages)."""
    values = np.asarray(list(sequences), dtype=np.int64)
    return values.size >= 2 and bool(np.all(np.diff(np.sort(values)) == 1))


def sequence_gaps(sequences: Iterable[int]) -> int:
    """Messages missing between the first and the last sequence number received (duplicates
    ignored): what a receiver can count without the sender's file."""
    values = np.unique(np.asarray(list(sequences), dtype=np.int64))
    if values.size == 0:
        return 0
    return int(values[-1] - values[0] + 1 - values.size)


@dataclass(frozen=True)
class Crossing:
    """One key across the link, inside the receiver's span (its first to last sequence number).

    ``expected``: sequence numbers in the span (publishers number every message, so this is what
    was published then); ``received``: how many the receiver holds; ``gaps`` = ``expected -
    received``, what the receiver counts alone; ``lost_on_link``: those the sender's witness
    recording holds and the receiver lacks (lost crossing, not before), ``lost_in_window`` the
    part of them the witness received inside ``window`` (e.g. the cut)."""

    key: str
    expected: int
    received: int
    gaps: int
    lost_on_link: int
    lost_in_window: int


def compare(
    sender: dict[str, KeyRecord], receiver: dict[str, KeyRecord], keys: Iterable[str], window_ns: tuple[int, int]
) -> list[Crossing]:
    """For each ``key`` of ``sender``: what the receiver got of what was published while both
    were recording; ``window_ns`` = ``(start, end)`` in receive time [ns since the Unix epoch]."""
    result = []
    for key in keys:
        near = dict(zip(sender[key].sequences, sender[key].log_ns, strict=True))
        got = set(receiver.get(key, KeyRecord()).sequences)
        if not got:  # nothing arrived: all the sender recorded was lost crossing
            in_window = sum(1 for t in near.values() if window_ns[0] <= t <= window_ns[1])
            result.append(Crossing(key, len(near), 0, len(near), len(near), in_window))
            continue
        low, high = min(got), max(got)
        lost = [near[q] for q in near if low <= q <= high and q not in got]
        in_window = sum(1 for t in lost if window_ns[0] <= t <= window_ns[1])
        expected = high - low + 1
        result.append(Crossing(key, expected, len(got), expected - len(got), len(lost), in_window))
    return result


def one_way_latency_ns(sender: KeyRecord, receiver: KeyRecord, exclude_ns: tuple[int, int] | None = None) -> np.ndarray:
    """Receive time on the far host minus receive time on the near host for each sequence number
    both hold [ns]: the extra time crossing costs (both clocks are the same machine's here; on
    two machines this needs synchronised clocks, e.g. PTP). ``exclude_ns``: leave out messages the
    near host received in this ``(start, end)`` [ns since the Unix epoch], e.g. a cut link."""
    near = dict(zip(sender.sequences, sender.log_ns, strict=True))
    low, high = exclude_ns if exclude_ns is not None else (1, 0)
    deltas = [
        far - near[seq]
        for seq, far in zip(receiver.sequences, receiver.log_ns, strict=True)
        if seq in near and not low <= near[seq] <= high
    ]
    return np.asarray(deltas, dtype=np.int64)
