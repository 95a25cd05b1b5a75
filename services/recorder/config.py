"""``surrogate record``'s configuration: one field per flag (``--out``, ``--decimate`` ...)."""

from __future__ import annotations

import time
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, field_validator

from services.recorder.backlog import DEFAULT_MAX_QUEUE_MB
from services.recorder.decimation import check_pattern, parse_decimation
from services.recorder.metadata import load_metadata_file, parse_pairs
from services.recorder.writer import COMPRESSION, WriterSettings, part_path


class RecorderConfig(BaseModel):
    """Where and how the recorder writes."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    out: str = Field("", description="output file; empty: <directory>/<namespace>-<date>-<time>.mcap")
    directory: str = Field("recordings", description="folder for default file names")
    compression: str = Field("zstd", description="chunk compression: zstd, lz4 or none")
    zstd_level: int = Field(
        1, ge=1, le=22, description="zstd level (1 is ~4x faster than 3 on camera frames, same ratio)"
    )
    chunk_size_mb: float = Field(4.0, gt=0, description="largest chunk before it is closed early [MB]")
    flush_period_s: float = Field(0.5, gt=0, le=1.0, description="close the open chunk at least this often [s]")
    split_size: float = Field(0.0, ge=0, description="start a new file after this many MB (0: never)")
    split_duration: float = Field(0.0, ge=0, description="start a new file after this many seconds (0: never)")
    max_queue_mb: float = Field(
        DEFAULT_MAX_QUEUE_MB,
        gt=0,
        description="bound of the queue between bus and disk [MB]; past it images and states are dropped "
        "before commands, intents and EEG, every drop counted",
    )
    fsync_every: float = Field(
        0.0, ge=0, description="fsync the file at least every S seconds, bounding what a power cut loses (0: never)"
    )
    lockstep_period_s: float = Field(
        0.1, gt=0, description="in a lockstep run, answer a tick this often once it is written: the queue stays short"
    )
    metadata: dict[str, str] = Field(default_factory=dict, description="KEY=VALUE entries for the metadata record")
    decimate: dict[str, float] = Field(
        default_factory=dict, description="KEY_EXPR=HZ: record at most HZ messages per second of sim time on those keys"
    )
    size_report_s: float = Field(60.0, ge=0, description="log how much the file grew every S seconds (0: never)")
    metadata_file: str = Field("", description="JSON or YAML mapping added to the metadata record (stack, seeds)")

    @field_validator("metadata", mode="before")
    @classmethod
    def _parse_pairs(cls, value: object) -> object:
        return parse_pairs(value) if isinstance(value, list) else value

    @field_validator("decimate", mode="before")
    @classmethod
    def _parse_decimation(cls, value: object) -> object:
        if isinstance(value, list):
            return parse_decimation(value)
        if isinstance(value, dict):
            for pattern in value:
                check_pattern(pattern)
        return value

    @field_validator("compression")
    @classmethod
    def _check_compression(cls, value: str) -> str:
        if value not in COMPRESSION:
            raise ValueError(f"compression {value!r} is not one of {sorted(COMPRESSION)}")
        return value

    def settings(self) -> WriterSettings:
        return WriterSettings(
            compression=self.compression,  # type: ignore[arg-type]
            zstd_level=self.zstd_level,
            chunk_size_bytes=int(self.chunk_size_mb * 1e6),
            flush_period_s=self.flush_period_s,
            split_size_bytes=int(self.split_size * 1e6),
            split_duration_s=self.split_duration,
            fsync_every_s=self.fsync_every,
        )

    def output_path(self, namespace: str) -> Path:
        if self.out:
            return Path(self.out)
        stamp = time.strftime("%Y%m%d-%H%M%S")  # a file name, not a message stamp
        base = f"{namespace.replace('/', '_')}-{stamp}"
        path = Path(self.directory) / f"{base}.mcap"
        counter = 1  # a recorder restarted within the same second must not overwrite the last file
        while path.exists() or part_path(path, 0, True).exists():
            path = Path(self.directory) / f"{base}-{counter}.mcap"
            counter += 1
        return path

    def user_metadata(self) -> dict[str, str]:
        entries = load_metadata_file(Path(self.metadata_file)) if self.metadata_file else {}
        return entries | self.metadata
