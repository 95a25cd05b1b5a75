"""Make a recording cut short (``kill -9``, power loss, full disk) complete and seekable again.

A file the recorder did not close has no summary and no footer, so seeking readers
(``mcap.reader.make_reader`` on a file, Foxglove) refuse it. Every chunk flushed before the cut
is intact, though: :func:`iter_intact` walks the file front to back with the non-seeking
``StreamReader`` and stops at the first incomplete record; :func:`recover` streams what it finds
into a new, complete file (same schemas, channels, metadata, messages and timestamps).
"""

from __future__ import annotations

import struct
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from mcap.exceptions import McapError
from mcap.records import Attachment, Channel, DataEnd, Footer, McapRecord, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import Writer

from services.recorder.file_check import NotARecording, check_recording
from services.recorder.writer import COMPRESSION, LIBRARY, PROFILE, Compression


@dataclass
class ScanResult:
    """How far a front-to-back read of a file got."""

    complete: bool = False
    """``True`` if the data section ended properly (the file was closed)."""
    stopped_because: str = ""
    messages: int = 0
    first_log_time_ns: int | None = None
    last_log_time_ns: int | None = None


def iter_intact(path: Path, scan: ScanResult | None = None) -> Iterator[McapRecord]:
    """Schema, Channel, Message, Metadata and Attachment records of ``path`` in file order, up to
    the first truncated or corrupt record; ``scan`` (if given) says where and why it stopped."""
    scan = scan if scan is not None else ScanResult()
    with open(path, "rb") as stream:
        try:
            for record in StreamReader(stream, validate_crcs=True).records:
                if isinstance(record, DataEnd | Footer):
                    scan.complete = True
                    return  # the summary section only repeats what came before
                if isinstance(record, Message):
                    scan.messages += 1
                    first = scan.first_log_time_ns
                    scan.first_log_time_ns = record.log_time if first is None else min(first, record.log_time)
                    last = scan.last_log_time_ns
                    scan.last_log_time_ns = record.log_time if last is None else max(last, record.log_time)
                if isinstance(record, Schema | Channel | Message | Metadata | Attachment):
                    yield record
        except (McapError, struct.error, EOFError, ValueError, OSError) as exc:
            # EndOfFile (a McapError), a short read inside a record header, a chunk cut in half
            # (CRC or decompression error): everything before it is intact.
            scan.stopped_because = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__


@dataclass(frozen=True)
class RecoveryReport:
    source: Path
    output: Path
    messages: int
    channels: int
    was_complete: bool
    first_log_time_ns: int | None
    last_log_time_ns: int | None
    stopped_because: str

    @property
    def lost_data(self) -> bool:
        """The source was cut short: whatever followed its last intact record is gone."""
        return not self.was_complete

    def describe(self) -> str:
        wrote = f"wrote {self.messages} messages on {self.channels} channels to {self.output}"
        if self.was_complete:
            return f"{self.source} was already complete; {wrote}"
        return (
            f"{self.source} was cut short ({self.stopped_because or 'EOF'}); recovered {describe_span(self)}; "
            f"{wrote}; whatever followed is lost"
        )


def describe_span(scan: ScanResult | RecoveryReport) -> str:
    """``"1520 messages, 3.42 s of log time"`` (what a front-to-back read got)."""
    messages = scan.messages
    if scan.first_log_time_ns is None or scan.last_log_time_ns is None:
        return f"{messages} messages"
    span_s = (scan.last_log_time_ns - scan.first_log_time_ns) * 1e-9
    return f"{messages} messages, {span_s:.2f} s of log time"


def default_recovered_path(source: Path) -> Path:
    return source.with_name(f"{source.stem}.recovered{source.suffix}")


def recover(source: Path, output: Path | None = None, compression: Compression = "zstd") -> RecoveryReport:
    """Rewrite the intact part of ``source`` as a complete MCAP file (default
    ``<stem>.recovered.mcap`` beside it). Streams: memory use does not grow with the file.

    Raises :class:`~services.recorder.file_check.NotARecording` (and writes nothing) when
    ``source`` is missing, empty or not MCAP; the report's ``lost_data`` says it was cut short."""
    check_recording(source)
    output = output or default_recovered_path(source)
    if output.resolve() == source.resolve():
        raise ValueError(f"the recovered file must not overwrite its source {source}; choose another output")
    scan = ScanResult()
    schema_ids: dict[int, int] = {}
    channel_ids: dict[int, int] = {}
    written = 0
    with open(output, "wb") as stream:
        writer = Writer(stream, compression=COMPRESSION[compression])
        writer.start(profile=PROFILE, library=LIBRARY)
        for record in iter_intact(source, scan):
            if isinstance(record, Schema):
                schema_ids[record.id] = writer.register_schema(record.name, record.encoding, record.data)
            elif isinstance(record, Channel):
                channel_ids[record.id] = writer.register_channel(
                    record.topic, record.message_encoding, schema_ids.get(record.schema_id, 0), record.metadata
                )
            elif isinstance(record, Message) and record.channel_id in channel_ids:
                writer.add_message(
                    channel_ids[record.channel_id], record.log_time, record.data, record.publish_time, record.sequence
                )
                written += 1
            elif isinstance(record, Metadata):
                writer.add_metadata(record.name, record.metadata)
            elif isinstance(record, Attachment):
                writer.add_attachment(record.create_time, record.log_time, record.name, record.media_type, record.data)
        writer.add_metadata(
            "surrogate.recovered",
            {
                "source": source.name,
                "was_complete": str(scan.complete).lower(),
                "stopped_because": scan.stopped_because,
            },
        )
        writer.finish()
    return RecoveryReport(
        source,
        output,
        written,
        len(channel_ids),
        scan.complete,
        scan.first_log_time_ns,
        scan.last_log_time_ns,
        scan.stopped_because,
    )


EXIT_NOT_A_RECORDING = 2
EXIT_LOST_DATA = 3
"""Exit status when data was lost: a file cut short, a recording that dropped samples (as
``mcap recover`` exits 3 when it lost data)."""


def recover_command(source: Path, output: Path | None) -> int:
    """``surrogate record --recover FILE``: 0 if FILE was complete, 3 if it was cut short (the
    intact part is written, the rest is lost), 2 if it is not a recording (nothing is written)."""
    try:
        report = recover(source, output)
    except NotARecording as exc:
        print(f"surrogate record --recover: {exc}; nothing written", file=sys.stderr)
        return EXIT_NOT_A_RECORDING
    except (OSError, ValueError) as exc:
        print(f"surrogate record --recover: cannot recover {source}: {exc}", file=sys.stderr)
        return EXIT_NOT_A_RECORDING
    if report.lost_data:
        print(f"surrogate record --recover: {report.describe()}", file=sys.stderr)
        return EXIT_LOST_DATA
    print(report.describe())
    return 0
