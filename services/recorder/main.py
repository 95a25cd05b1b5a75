"""``surrogate record``: everything on ``<ns>/**`` into MCAP under ``recordings/``.

One channel per key with its JSON Schema; log time = receive time, publish time = header stamp
(sim time); zstd chunks flushed every 0.5 s, so ``kill -9`` loses at most that much; samples that
fail validation are kept raw on ``<ns>/_invalid`` with the reason.

  surrogate record                                  # recordings/<ns>-<date>-<time>.mcap
  surrogate record --out run.mcap --split-size 500  # run_000.mcap, run_001.mcap, ... (MB)
  surrogate record --metadata seed=3 --metadata-file compose/drink.yaml
  surrogate record --decimate 'sim/camera/*=5'      # camera keys at most 5 per second of sim time
  surrogate record --recover recordings/cut.mcap    # complete a file left by kill -9
"""

from __future__ import annotations

import argparse
import gc
import logging
import os
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from pydantic import ValidationError

from services.bus_api import Bus, BusError
from services.config import add_bus_arguments, bus_config_from_args
from services.logs import setup_logging
from services.recorder.backlog import Backlog
from services.recorder.config import RecorderConfig
from services.recorder.decimation import Decimator
from services.recorder.lockstep import RecorderLockstep
from services.recorder.metadata import recording_metadata
from services.recorder.recover import EXIT_LOST_DATA, recover_command
from services.recorder.size_report import SizeReport
from services.recorder.writer import McapRecording
from services.runtime import Heartbeat, add_config_arguments, config_overrides, install_stop_signals
from services.supervisor.orphan import watch_orphaning

SERVICE = "recorder"
DEGRADED_FILL = 0.8
"""Queue fill (fraction of its bound) above which the heartbeat reports ``degraded``."""
DEGRADED_AFTER_DROP_S = 10.0
"""The heartbeat stays ``degraded`` this long after the latest drop [s]."""
GIL_SWITCH_INTERVAL_S = 0.001
"""The transport thread stamps receive times only once it holds the GIL; Python's default 5 ms
switch interval would let the writer thread delay those stamps by up to 5 ms."""
log = logging.getLogger("surrogate.recorder")


@dataclass(frozen=True)
class Recorded:
    """What :func:`run` wrote and what its queue bound made it drop."""

    paths: list[Path]
    dropped: dict[str, int]
    """Key → samples dropped (empty: nothing was lost)."""

    def describe_drops(self, max_queue_mb: float) -> str:
        per_key = ", ".join(f"{key} {n}" for key, n in sorted(self.dropped.items(), key=lambda kv: -kv[1]))
        return (
            f"dropped {sum(self.dropped.values())} samples ({per_key}): the queue reached its bound of "
            f"{max_queue_mb:g} MB because the disk did not keep up (raise --max-queue-mb, lower --zstd-level, "
            "or record fewer keys)"
        )


def run(bus: Bus, cfg: RecorderConfig, stop: threading.Event, argv: list[str] | None = None) -> Recorded:
    """Record until ``stop`` is set; returns the files written and the samples dropped.

    The transport thread only enqueues ``(key, payload, receive_ns)`` into a :class:`Backlog`
    bounded to ``max_queue_mb`` (its docstring states the drop policy); this thread validates and
    writes, so a slow disk delays the file, never the bus. The liveliness token is declared once
    the subscription is in place, so whoever waits for it misses nothing.
    """
    metadata = recording_metadata(bus.namespace, cfg.user_metadata(), argv)
    metadata["recorder_config"] = cfg.model_dump_json()
    decimator = Decimator(cfg.decimate, bus.namespace) if cfg.decimate else None
    recording = McapRecording(
        cfg.output_path(bus.namespace), bus.namespace, metadata, cfg.settings(), decimator=decimator
    )
    size_report = SizeReport(cfg.size_report_s)
    backlog = Backlog(int(cfg.max_queue_mb * 1e6), bus.namespace)

    def enqueue(key: str, payload: bytes) -> None:
        backlog.put(key, payload, time.time_ns())

    cancel = bus.subscribe_raw("**", enqueue)
    lockstep = RecorderLockstep(bus, cfg.lockstep_period_s)
    undeclare = bus.declare_alive(SERVICE)
    clock = bus.sim_clock()
    heartbeat = Heartbeat(bus, SERVICE, clock.now_ns).start()
    reporter = _Reporter(heartbeat, recording, backlog)
    gc.collect()
    gc.freeze()  # a full collection over the imported modules would stall receive stamps ~30 ms
    log.info("recording %s/** to %s (queue bound %g MB)", bus.namespace, recording.current_path, cfg.max_queue_mb)
    try:
        while not stop.is_set():
            wait_s = recording.flush_if_due()
            sample = backlog.get(timeout_s=min(wait_s, 0.1))
            if sample is not None:
                recording.write(sample.key, sample.payload, sample.receive_ns)
                lockstep.written(sample.key, sample.payload)
            reporter.maybe_report()
            if (growth := size_report.due(recording.size_bytes)) is not None:
                log.info("%s", growth)
    finally:
        lockstep.close()
        cancel()
        while (sample := backlog.get_nowait()) is not None:  # what arrived before the cancel is still recorded
            recording.write(sample.key, sample.payload, sample.receive_ns)
        recording.counts.dropped.update(backlog.drops_snapshot())
        paths = recording.close()
        reporter.report()
        heartbeat.beat()  # the final counts reach diag/recorder even if the last period was short
        heartbeat.stop()
        undeclare()
        invalid = sum(recording.counts.invalid.values())
        log.info(
            "wrote %d messages (%d invalid, %d dropped) on %d keys to %s",
            recording.counts.messages,
            invalid,
            backlog.dropped_total,
            len(recording.counts.written) + len(recording.counts.invalid),
            ", ".join(map(str, paths)),
        )
        decimated = recording.counts.decimated
        log.info(
            "%s; %d messages left out by --decimate%s",
            size_report.final(recording.size_bytes),
            sum(decimated.values()),
            f" ({', '.join(f'{k} {n}' for k, n in sorted(decimated.items()))})" if decimated else "",
        )
    return Recorded(paths, backlog.drops_snapshot())


class _Reporter:
    """Keeps ``diag/recorder``'s state and detail current (about every 0.25 s)."""

    PERIOD_S = 0.25

    def __init__(self, heartbeat: Heartbeat, recording: McapRecording, backlog: Backlog) -> None:
        self._heartbeat, self._recording, self._backlog = heartbeat, recording, backlog
        self._last_s = 0.0
        self._last_dropped = 0
        self._last_drop_s = -1e9

    def maybe_report(self) -> None:
        if time.monotonic() - self._last_s >= self.PERIOD_S:
            self.report()

    def report(self) -> None:
        now = self._last_s = time.monotonic()
        backlog, counts = self._backlog, self._recording.counts
        dropped = backlog.dropped_total
        if dropped != self._last_dropped:
            self._last_dropped, self._last_drop_s = dropped, now
        full = backlog.size_bytes > DEGRADED_FILL * backlog.max_bytes
        self._heartbeat.state = "degraded" if full or now - self._last_drop_s < DEGRADED_AFTER_DROP_S else "running"
        drops = ", ".join(f"{bus_key} {n}" for bus_key, n in backlog.drops_snapshot().items())
        self._heartbeat.detail = (
            f"{self._recording.current_path.name}: {counts.messages} messages, "
            f"{sum(counts.invalid.values())} invalid, backlog {len(backlog)} "
            f"({backlog.size_bytes / 1e6:.1f} of {backlog.max_bytes / 1e6:g} MB), "
            f"dropped {dropped}" + (f" ({drops})" if drops else "")
        )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="surrogate record", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_config_arguments(parser, RecorderConfig)
    parser.add_argument("--metadata", action="append", metavar="KEY=VALUE", help="metadata entry (repeatable)")
    parser.add_argument(
        "--decimate",
        action="append",
        metavar="KEY_EXPR=HZ",
        help="record at most HZ messages per second of sim time on keys matching KEY_EXPR, e.g. 'sim/camera/*=5' "
        "(repeatable; the first match applies; skipped messages are counted, not lost)",
    )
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
        bus = open_bus(bus_config_from_args(args, role="evaluator"))
    except BusError as exc:
        log.error("%s", exc)
        return 2
    with bus:
        log.info("%s up (pid %d, %s)", SERVICE, os.getpid(), bus.cfg.describe())
        stop_watching = watch_orphaning(stop.set, bus.cfg.connect)  # supervisor gone, router gone for good
        try:
            recorded = run(bus, cfg, stop, ["surrogate", "record", *(argv if argv is not None else sys.argv[1:])])
        finally:
            stop_watching()
    if recorded.dropped:
        print(f"surrogate record: {recorded.describe_drops(cfg.max_queue_mb)}", file=sys.stderr)
        return EXIT_LOST_DATA
    return 0


if __name__ == "__main__":
    sys.exit(main())
