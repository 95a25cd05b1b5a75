"""Samples from the bus → MCAP files: one channel per key, chunked, compressed, flushed, split.

Each accepted sample is written with its bytes unchanged; ``log_time`` is the wall-clock receive
time [ns since the Unix epoch], ``publish_time`` the header's sim-time stamp [ns], ``sequence``
the header's ``seq`` (mod 2³²). A sample that fails validation (unknown key, malformed JSON,
wrong type, missing field, non-finite number, oversized payload) goes to ``<ns>/_invalid`` as an
:class:`~services.recorder.invalid.InvalidSample` with the reason; nothing received is dropped.
Valid samples a :class:`~services.recorder.decimation.Decimator` leaves out (``--decimate``) are
counted per key in ``Counts.decimated`` and the summary's ``decimated_per_key``.

Crash safety: the chunk in progress is closed and handed to the OS at least every
``flush_period_s``, so a ``kill -9`` loses at most that much traffic; the complete chunks on disk
are read back by :func:`services.recorder.recover.recover`.
"""

from __future__ import annotations

import json
import logging
import os
import time
from collections import Counter
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Literal

from mcap.writer import CompressionType, Writer

from schemas.base import Message
from services.codec import DecodeError, decode
from services.recorder.channels import ChannelTable
from services.recorder.compression import DEFAULT_ZSTD_LEVEL, set_zstd_level
from services.recorder.decimation import Decimator
from services.recorder.invalid import INVALID_CHANNEL, InvalidSample
from services.recorder.metadata import METADATA_NAME, SUMMARY_NAME
from services.subscription import RateLimitedLog

Compression = Literal["zstd", "lz4", "none"]
COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
PROFILE = ""  # no ROS profile: JSON messages with JSON Schemas
LIBRARY = "surrogate-recorder"
log = logging.getLogger("surrogate.recorder")


@dataclass(frozen=True)
class WriterSettings:
    """How files are written. Sizes in bytes, durations in seconds (0: never split)."""

    compression: Compression = "zstd"
    zstd_level: int = DEFAULT_ZSTD_LEVEL
    chunk_size_bytes: int = 4 << 20
    flush_period_s: float = 0.5
    split_size_bytes: int = 0
    split_duration_s: float = 0.0
    fsync_every_s: float = 0.0
    """``fsync`` the file at a flush at least this long after the last one (0: never, the OS
    writes dirty pages back by itself). Bounds what a power cut loses to about this long."""

    def __post_init__(self) -> None:
        if self.compression not in COMPRESSION:
            raise ValueError(f"compression {self.compression!r} is not one of {sorted(COMPRESSION)}")
        if self.flush_period_s <= 0 or self.flush_period_s > 1.0:
            raise ValueError(
                f"flush_period_s must be in (0, 1] s so a crash loses at most 1 s, got {self.flush_period_s}"
            )
        if self.chunk_size_bytes <= 0 or self.split_size_bytes < 0 or self.split_duration_s < 0:
            raise ValueError("chunk size must be positive and split limits non-negative")
        if self.fsync_every_s < 0:
            raise ValueError(f"fsync_every_s must be >= 0 s (0: never), got {self.fsync_every_s}")

    @property
    def splits(self) -> bool:
        return self.split_size_bytes > 0 or self.split_duration_s > 0


def part_path(out: Path, index: int, split: bool) -> Path:
    """``run.mcap`` itself when not splitting, else ``run_000.mcap``, ``run_001.mcap``, ..."""
    return out.with_name(f"{out.stem}_{index:03d}{out.suffix}") if split else out


@dataclass
class Counts:
    """What one recording (all its parts) received, per key."""

    written: Counter[str] = field(default_factory=Counter)
    invalid: Counter[str] = field(default_factory=Counter)
    bytes_in: int = 0
    messages: int = 0
    """Every sample, valid or not."""
    first_log_ns: int | None = None
    last_log_ns: int = 0
    last_write_ns: int = 0
    """Wall-clock time [ns] the latest sample was handed to the MCAP writer (its backlog drained)."""
    max_lag_ns: int = 0
    """Longest time [ns] from a sample's receive to its hand-over to the MCAP writer (queueing)."""
    dropped: Counter[str] = field(default_factory=Counter)
    """Key → samples the recorder's bounded queue dropped before they reached the writer (set
    by its owner, :func:`services.recorder.main.run`)."""
    decimated: Counter[str] = field(default_factory=Counter)
    """Key → valid samples left out on purpose by ``--decimate`` (not a loss)."""


class _Part:
    """One open MCAP file."""

    def __init__(self, path: Path, settings: WriterSettings, metadata: Mapping[str, str]) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        if settings.compression == "zstd":
            set_zstd_level(settings.zstd_level)
        self.path = path
        self.stream: IO[bytes] = open(path, "wb")  # noqa: SIM115 (closed in close())
        self.writer = Writer(
            self.stream,
            chunk_size=settings.chunk_size_bytes,
            compression=COMPRESSION[settings.compression],
        )
        self.writer.start(profile=PROFILE, library=LIBRARY)
        self.writer.add_metadata(METADATA_NAME, dict(metadata))
        self.channels = ChannelTable(self.writer.register_schema, self.writer.register_channel)
        self.first_log_ns: int | None = None
        self.unflushed = 0
        self.counts: Counter[str] = Counter()
        self.writer.flush()  # header and metadata reach the disk before any message

    def size_bytes(self) -> int:
        return self.stream.tell()

    def close(self, summary: Mapping[str, str], fsync: Callable[[int], None] | None = None) -> None:
        self.writer.add_metadata(SUMMARY_NAME, dict(summary))
        self.writer.finish()
        self.stream.flush()
        if fsync is not None:  # the summary and footer came after the last periodic fsync
            fsync(self.stream.fileno())
        self.stream.close()


class McapRecording:
    """Writes bus samples into ``out`` (or its numbered parts when splitting).

    Not thread-safe: one writer thread calls :meth:`write`, :meth:`flush_if_due` and
    :meth:`close`; the transport thread only enqueues.
    """

    def __init__(
        self,
        out: Path,
        namespace: str,
        metadata: Mapping[str, str],
        settings: WriterSettings | None = None,
        monotonic: Callable[[], float] = time.monotonic,
        fsync: Callable[[int], None] = os.fsync,
        decimator: Decimator | None = None,
    ) -> None:
        self.out = out
        self.namespace = namespace
        self.metadata = dict(metadata)
        self.settings = settings or WriterSettings()
        self.counts = Counts()
        self.paths: list[Path] = []
        self._monotonic = monotonic
        self._fsync = fsync
        self._decimator = decimator
        self._closed_bytes = 0
        self._invalid_key = f"{namespace}/{INVALID_CHANNEL}"
        self._log_invalid = RateLimitedLog(log, logging.WARNING)
        self._part: _Part | None = None
        self._last_flush = monotonic()
        self._last_fsync = self._last_flush
        self._open_next()

    # -- writing -------------------------------------------------------------------------
    def write(self, key: str, payload: bytes, receive_ns: int) -> bool:
        """Record one sample received at ``receive_ns``; ``True`` if it was valid on its key."""
        part = self._part_for(receive_ns)
        counts = self.counts
        counts.bytes_in += len(payload)
        counts.messages += 1
        if counts.first_log_ns is None:
            counts.first_log_ns = receive_ns
        counts.last_log_ns = max(counts.last_log_ns, receive_ns)
        try:
            return self._write(part, key, payload, receive_ns)
        finally:
            counts.last_write_ns = now_ns = time.time_ns()
            counts.max_lag_ns = max(counts.max_lag_ns, now_ns - receive_ns)

    def _write(self, part: _Part, key: str, payload: bytes, receive_ns: int) -> bool:
        try:
            decoded = decode(key, payload, self.namespace)
        except DecodeError as exc:
            self._write_invalid(part, key, payload, exc.reason, receive_ns)
            self._log_invalid(
                key,
                f"kept invalid sample from {key} on {self._invalid_key}: {exc.reason}",
                self.counts.invalid[key],
                exc.kind,
            )
            return False
        stamp_ns, seq = _stamp(decoded.message, receive_ns)
        if self._decimator is not None and not self._decimator.keep(key, stamp_ns):
            self.counts.decimated[key] += 1
            return True
        info = part.channels.channel(key, decoded.topic.model, decoded.topic)
        part.writer.add_message(info.channel_id, receive_ns, payload, stamp_ns, seq)
        part.unflushed += 1
        part.counts[key] += 1
        self.counts.written[key] += 1
        if self.settings.split_size_bytes and part.size_bytes() >= self.settings.split_size_bytes:
            self._rotate()
        return True

    def _write_invalid(self, part: _Part, key: str, payload: bytes, reason: str, receive_ns: int) -> None:
        record = InvalidSample(key=key, reason=reason, size_bytes=len(payload), payload=payload)
        info = part.channels.channel(self._invalid_key, InvalidSample)
        part.writer.add_message(info.channel_id, receive_ns, record.model_dump_json().encode(), receive_ns)
        part.unflushed += 1
        part.counts[self._invalid_key] += 1
        self.counts.invalid[key] += 1

    def _part_for(self, receive_ns: int) -> _Part:
        part = self._part
        assert part is not None, "recording is closed"
        if part.first_log_ns is None:
            part.first_log_ns = receive_ns
        elif self.settings.split_duration_s and receive_ns - part.first_log_ns >= self.settings.split_duration_s * 1e9:
            self._rotate()
            part = self._part
            assert part is not None
            part.first_log_ns = receive_ns
        return part

    # -- flushing, splitting, closing ----------------------------------------------------
    def flush_if_due(self) -> float:
        """Flush the open chunk if ``flush_period_s`` has passed; seconds until the next flush."""
        now = self._monotonic()
        due = self._last_flush + self.settings.flush_period_s
        if now < due:
            return due - now
        self.flush()
        return self.settings.flush_period_s

    def flush(self) -> None:
        """Close the chunk in progress and hand every written byte to the OS; ``fsync`` too if
        ``fsync_every_s`` has passed since the last one."""
        self._last_flush = now = self._monotonic()
        if self._part is not None and self._part.unflushed:
            self._part.writer.flush()
            self._part.unflushed = 0
            every = self.settings.fsync_every_s
            if every and now - self._last_fsync >= every:
                self._sync(self._part)
                self._last_fsync = now

    def _sync(self, part: _Part) -> None:
        self._fsync(part.stream.fileno())

    def _open_next(self) -> None:
        index = len(self.paths)
        path = part_path(self.out, index, self.settings.splits)
        meta = self.metadata | ({"part": str(index)} if self.settings.splits else {})
        if index:
            meta["previous_part"] = self.paths[-1].name
        self._part = _Part(path, self.settings, meta)
        self.paths.append(path)

    def _rotate(self) -> None:
        self._close_part()
        self._open_next()

    def _close_part(self) -> None:
        if self._part is None:
            return
        part, self._part = self._part, None
        c = self.counts
        part.close(
            {
                "complete": "true",
                "messages": str(sum(part.counts.values())),
                "per_key": _json(part.counts),
                "first_log_ns": str(c.first_log_ns or 0),
                "last_log_ns": str(c.last_log_ns),
                "last_write_ns": str(c.last_write_ns),
                "max_lag_ns": str(c.max_lag_ns),
                "dropped": str(sum(c.dropped.values())),
                "dropped_per_key": _json(c.dropped),
                "decimated_per_key": _json(c.decimated),
                "closed_ns": str(time.time_ns()),
            },
            self._fsync if self.settings.fsync_every_s else None,
        )
        self._closed_bytes += part.path.stat().st_size

    def close(self) -> list[Path]:
        """Finish the file (summary, indexes, footer); returns every part written."""
        self._close_part()
        return list(self.paths)

    @property
    def current_path(self) -> Path:
        return self.paths[-1]

    @property
    def size_bytes(self) -> int:
        """Bytes handed to the OS so far, every part together."""
        return self._closed_bytes + (self._part.size_bytes() if self._part is not None else 0)


def _stamp(message: Message, receive_ns: int) -> tuple[int, int]:
    header = getattr(message, "header", None)
    if header is None:
        return receive_ns, 0
    return int(header.stamp_ns), int(header.seq) & 0xFFFFFFFF


def _json(counts: Counter[str]) -> str:
    return json.dumps(dict(sorted(counts.items())))
