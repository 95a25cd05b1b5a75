"""``surrogate record``: everything on ``<ns>/**`` into MCAP under ``recordings/``.

One channel per key with its JSON Schema; log time = receive time, publish time = header stamp
(sim time); zstd chunks flushed every 0.5 s, so ``kill -9`` loses at most that much; samples that
fail validation are kept raw on ``<ns>/_invalid`` with the reason.

  surrogate record                                  # recordings/<ns>-<date>-<time>.mcap
  surrogate record --out run.mcap --split-size 500  # run_000.mcap, run_001.mcap, ... (MB)
  surrogate record --metadata seed=3 --metadata-file compose/drink.yaml
  surrogate record --recover recordings/cut.mcap    # complete a file left by kill -9
"""

from __future__ import annotations

import argparse
import gc
import logging
import os
import queue
import sys
import threading
import time
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from services.bus_api import Bus, BusError
from services.clock import SimClock
from services.config import add_bus_arguments, bus_config_from_args
from services.logs import setup_logging
from services.recorder.file_check import NotARecording
from services.recorder.metadata import load_metadata_file, parse_pairs, recording_metadata
from services.recorder.recover import recover
from services.recorder.writer import COMPRESSION, McapRecording, WriterSettings, part_path
from services.runtime import Heartbeat, add_config_arguments, config_overrides, install_stop_signals

SERVICE = "recorder"
EXIT_NOT_A_RECORDING = 2
EXIT_LOST_DATA = 3
"""Exit status when data was lost: a recovered file that was cut short, a recording that dropped
samples (as ``mcap recover`` exits 3 when it lost data)."""
BACKLOG_DEGRADED = 20_000
"""Queued samples above which the heartbeat reports ``degraded`` (the disk is not keeping up)."""
GIL_SWITCH_INTERVAL_S = 0.001
"""The transport thread stamps receive times only once it holds the GIL; Python's default 5 ms
switch interval would let the writer thread delay those stamps by up to 5 ms."""
log = logging.getLogger("surrogate.recorder")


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
    metadata: dict[str, str] = Field(default_factory=dict, description="KEY=VALUE entries for the metadata record")
    metadata_file: str = Field("", description="JSON or YAML mapping added to the metadata record (stack, seeds)")

    @field_validator("metadata", mode="before")
    @classmethod
    def _parse_pairs(cls, value: object) -> object:
        return parse_pairs(value) if isinstance(value, list) else value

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


def run(bus: Bus, cfg: RecorderConfig, stop: threading.Event, argv: list[str] | None = None) -> list[Path]:
    """Record until ``stop`` is set; returns the files written.

    The transport thread only enqueues ``(key, payload, receive_ns)``; this thread validates and
    writes, so a slow disk delays the file, never the bus. The liveliness token is declared once
    the subscription is in place, so whoever waits for it misses nothing.
    """
    metadata = recording_metadata(bus.namespace, cfg.user_metadata(), argv)
    metadata["recorder_config"] = cfg.model_dump_json()
    recording = McapRecording(cfg.output_path(bus.namespace), bus.namespace, metadata, cfg.settings())
    samples: queue.SimpleQueue[tuple[str, bytes, int]] = queue.SimpleQueue()

    def enqueue(key: str, payload: bytes) -> None:
        samples.put((key, payload, time.time_ns()))

    cancel = bus.subscribe_raw("**", enqueue)
    undeclare = bus.declare_alive(SERVICE)
    clock = SimClock(bus)
    heartbeat = Heartbeat(bus, SERVICE, clock.now_ns).start()
    gc.collect()
    gc.freeze()  # a full collection over the imported modules would stall receive stamps ~30 ms
    log.info("recording %s/** to %s", bus.namespace, recording.current_path)
    try:
        while not stop.is_set():
            wait_s = recording.flush_if_due()
            try:
                key, payload, receive_ns = samples.get(timeout=min(wait_s, 0.1))
            except queue.Empty:
                _report(heartbeat, recording, samples.qsize())
                continue
            recording.write(key, payload, receive_ns)
            if recording.counts.messages % 1000 == 0:
                _report(heartbeat, recording, samples.qsize())
    finally:
        cancel()
        while True:  # what arrived before the cancel is still recorded
            try:
                recording.write(*samples.get_nowait())
            except queue.Empty:
                break
        paths = recording.close()
        heartbeat.stop()
        clock.close()
        undeclare()
        invalid = sum(recording.counts.invalid.values())
        log.info(
            "wrote %d messages (%d invalid) on %d keys to %s",
            recording.counts.messages,
            invalid,
            len(recording.counts.written) + len(recording.counts.invalid),
            ", ".join(map(str, paths)),
        )
    return paths


def _report(heartbeat: Heartbeat, recording: McapRecording, backlog: int) -> None:
    heartbeat.state = "degraded" if backlog > BACKLOG_DEGRADED else "running"
    heartbeat.detail = (
        f"{recording.current_path.name}: {recording.counts.messages} messages, "
        f"{sum(recording.counts.invalid.values())} invalid, backlog {backlog}"
    )


def recover_command(source: Path, output: Path | None) -> int:
    """``surrogate record --recover FILE``: 0 if FILE was complete, 3 if it was cut short (the
    intact part is written, the rest is lost, as ``mcap recover`` exits 3), 2 if it is not a
    recording (nothing is written)."""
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


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="surrogate record", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_config_arguments(parser, RecorderConfig)
    parser.add_argument("--metadata", action="append", metavar="KEY=VALUE", help="metadata entry (repeatable)")
    parser.add_argument(
        "--recover",
        type=Path,
        metavar="FILE",
        help="rewrite a recording cut short into a complete file (--out, default FILE.recovered.mcap), then exit",
    )
    add_bus_arguments(parser)
    parser.add_argument("--log-level", default=None, help="DEBUG, INFO, WARNING (env SURROGATE_LOG)")
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    setup_logging(SERVICE, args.log_level)
    if args.recover is not None:
        return recover_command(args.recover, Path(args.out) if args.out else None)
    try:
        cfg = RecorderConfig(**config_overrides(args, RecorderConfig))  # type: ignore[arg-type]
        cfg.user_metadata()
    except (ValidationError, ValueError) as exc:
        parser.error(f"invalid configuration: {exc}")
    from services.bus import open_bus  # only main() pulls zenoh in

    sys.setswitchinterval(GIL_SWITCH_INTERVAL_S)
    stop = threading.Event()
    install_stop_signals(stop)
    try:
        bus = open_bus(bus_config_from_args(args))
    except BusError as exc:
        log.error("%s", exc)
        return 2
    with bus:
        log.info("%s up (pid %d, %s)", SERVICE, os.getpid(), bus.cfg.describe())
        run(bus, cfg, stop, ["surrogate", "record", *(argv if argv is not None else sys.argv[1:])])
    return 0


if __name__ == "__main__":
    sys.exit(main())
