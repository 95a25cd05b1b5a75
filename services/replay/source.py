"""Messages of a recording in log-time order, with the namespace it was recorded in."""

from __future__ import annotations

import logging
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Message, Metadata, Schema

from schemas.registry import DEFAULT_NAMESPACE
from services.recorder.file_check import NotARecording, check_recording
from services.recorder.invalid import InvalidSample
from services.recorder.metadata import METADATA_NAME
from services.recorder.recover import ScanResult, iter_intact

log = logging.getLogger("surrogate.replay")


@dataclass(frozen=True)
class RecordedMessage:
    key: str
    """The key it was recorded on (the channel's topic), e.g. ``surrogate/sim/clock``."""
    log_time_ns: int
    """Receive time at the recorder [ns since the Unix epoch]."""
    publish_time_ns: int
    """Header stamp (sim time) [ns]."""
    data: bytes
    schema_name: str

    @property
    def invalid(self) -> bool:
        return self.schema_name == InvalidSample.schema_name


class RecordingError(RuntimeError):
    """A file that is not a readable recording."""


def recorded_namespace(path: Path) -> str:
    """The namespace in the file's ``surrogate.recording`` metadata (default ``surrogate``)."""
    for record in _metadata(path):
        if record.name == METADATA_NAME and record.metadata.get("namespace"):
            return record.metadata["namespace"]
    return DEFAULT_NAMESPACE


def recorded_keys(path: Path) -> set[str]:
    """The keys (channel topics) of ``path``: from its summary, or front to back if it has none."""
    try:
        with open(path, "rb") as stream:
            summary = make_reader(stream).get_summary()
        if summary is not None:
            return {channel.topic for channel in summary.channels.values()}
    except (McapError, ValueError, OSError, AssertionError):
        pass
    return {record.topic for record in iter_intact(path) if isinstance(record, Channel)}


def _metadata(path: Path) -> list[Metadata]:
    try:
        with open(path, "rb") as stream:
            return list(make_reader(stream).iter_metadata())
    except (McapError, ValueError, OSError, AssertionError):
        return [r for r in iter_intact(path) if isinstance(r, Metadata)]


class TruncatedRecording(RecordingError):
    """A recording cut short: its intact part was replayed, the rest is missing."""


def read_messages(path: Path, scan: ScanResult | None = None) -> Iterator[RecordedMessage]:
    """Every message of ``path`` in log-time order. A file without summary (cut short by
    ``kill -9``) is read front to back up to its last intact chunk, with a warning; ``scan``
    (if given) then says how far it got and why it stopped (``complete`` for an indexed file)."""
    try:
        check_recording(path)
    except NotARecording as exc:
        raise RecordingError(str(exc)) from None
    scan = scan if scan is not None else ScanResult()
    try:
        with open(path, "rb") as stream:
            reader = make_reader(stream)
            summary = reader.get_summary()
            if summary is None:
                raise McapError("no summary")
            scan.complete = True
            for schema, channel, message in reader.iter_messages(log_time_order=True):
                yield _recorded(schema, channel, message)
            return
    except (McapError, ValueError, AssertionError) as exc:  # mcap raises several kinds on a cut file
        log.warning(
            "%s has no index (%s): reading it front to back; `surrogate record --recover` completes it", path, exc
        )
    yield from _read_front_to_back(path, scan)


def _read_front_to_back(path: Path, scan: ScanResult) -> Iterator[RecordedMessage]:
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    for record in iter_intact(path, scan):
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, Message) and record.channel_id in channels:
            channel = channels[record.channel_id]
            yield _recorded(schemas.get(channel.schema_id), channel, record)


def _recorded(schema: Schema | None, channel: Channel, message: Message) -> RecordedMessage:
    return RecordedMessage(
        key=channel.topic,
        log_time_ns=message.log_time,
        publish_time_ns=message.publish_time,
        data=message.data,
        schema_name=schema.name if schema is not None else "",
    )
