"""``surrogate replay FILE``: republish a recording with its original timing.

  surrogate replay recordings/run.mcap                      # as recorded
  surrogate replay run.mcap --rate 2 --loop                 # twice as fast, forever
  surrogate replay run.mcap --start 10 --end 20             # seconds from the start of the file
  surrogate replay run.mcap --topics 'bci/*' --topics 'sim/camera/*'
  surrogate replay run.mcap --namespace robot2              # recorded namespace -> robot2
  surrogate replay run.mcap --exclude 'sim/camera/*'        # everything but the cameras
  surrogate replay run.mcap --clock 100 --rate 2            # no sim/clock recorded: publish one

Timing follows the recorded log (receive) times. The recorded ``sim/clock`` is always
republished (``--no-clock`` to skip it), so services on sim time follow the replay; a recording
without one gets a clock with ``--clock HZ`` (sim time = seconds since its first message,
``real_time_factor`` = ``--rate``), as ``ros2 bag play --clock`` does; samples the
recorder kept as invalid are skipped unless ``--include-invalid``, and so are the recorded
heartbeats (``diag/*``, they describe processes that are not running now) unless ``--exclude``
is given. Several files (split parts)
play as one timeline.
"""

from __future__ import annotations

import argparse
import gc
import logging
import sys
import threading
import time
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, model_validator

from schemas.registry import CLOCK_TOPIC, HEARTBEAT_TOPIC, KeyError_, Topic, topic, topic_for_key
from schemas.robot import Clock
from services.bus_api import Bus
from services.recorder.file_check import NotARecording, check_recording
from services.recorder.recover import ScanResult, describe_span
from services.replay.clock_ticks import ClockTicks
from services.replay.pacing import Pacer
from services.replay.selection import Selection
from services.replay.source import RecordingError, TruncatedRecording, read_messages, recorded_keys, recorded_namespace
from services.runtime import service_main

log = logging.getLogger("surrogate.replay")
EXIT_NOT_A_RECORDING = 2
EXIT_LOST_DATA = 3
"""A recording cut short: its intact part was replayed, the rest could not be."""


class ReplayConfig(BaseModel):
    """What to replay and how fast."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    files: list[Path] = Field(default_factory=list, description="recordings to play, in order")
    rate: float = Field(1.0, ge=0, description="speed factor (2: twice as fast; 0: as fast as possible)")
    loop: bool = Field(False, description="start again at the end, until stopped")
    start: float = Field(0.0, ge=0, description="skip the first START seconds of the recording")
    end: float = Field(0.0, ge=0, description="stop END seconds after the start of the recording (0: at its end)")
    topics: list[str] = Field(default_factory=list, description="topic globs to replay (default: all)")
    exclude: list[str] = Field(
        default_factory=lambda: [topic(HEARTBEAT_TOPIC).name_glob],
        description="topic globs not to replay (default: the recorded services' heartbeats)",
    )
    recorded_clock: bool = Field(True, description="republish the recorded sim/clock (--no-clock: do not)")
    clock_hz: float = Field(
        0.0,
        ge=0,
        description="publish sim/clock at this rate [Hz] from the recording's time when it has none "
        "(--clock HZ, as ros2 bag play --clock; 0: never)",
    )
    include_invalid: bool = Field(False, description="also resend the raw bytes of samples recorded as invalid")
    recorded_namespace: str = Field("", description="namespace of the recording (default: from its metadata)")
    delay_s: float = Field(0.5, ge=0, description="wait after connecting before the first message [s]")

    @model_validator(mode="after")
    def _clock_needs_a_rate(self) -> ReplayConfig:
        if self.clock_hz > 0 and self.rate == 0:
            raise ValueError(
                "--clock needs --rate > 0: at --rate 0 (as fast as possible) there is no real-time factor to publish"
            )
        return self


def _publish_topic(key: str, namespace: str) -> Topic | None:
    try:
        return topic_for_key(key, namespace)
    except KeyError_:
        return None


def play_once(
    bus: Bus,
    cfg: ReplayConfig,
    selection: Selection,
    pacer: Pacer,
    stop: threading.Event,
    scans: dict[Path, ScanResult] | None = None,
    clock_hz: float = 0.0,
) -> int:
    """One pass over the files; returns the number of messages sent (synthesised clock ticks
    not counted). ``scans`` (if given) gets, per file, how far it was read and why it stopped
    (a file cut short); ``clock_hz > 0`` interleaves ``sim/clock`` ticks (:class:`ClockTicks`)."""
    scans = scans if scans is not None else {}
    sent = 0
    first_log_ns: int | None = None
    ticks: ClockTicks | None = None
    clock_pub = bus.publisher(CLOCK_TOPIC) if clock_hz > 0 else None
    topics: dict[str, Topic | None] = {}
    pacer.restart()
    for path in cfg.files:
        scans[path] = ScanResult()
        for message in read_messages(path, scans[path]):
            if first_log_ns is None:
                first_log_ns = message.log_time_ns
                ticks = ClockTicks(clock_hz, cfg.rate, first_log_ns) if clock_pub is not None else None
            offset_s = (message.log_time_ns - first_log_ns) * 1e-9
            if selection.end_s is not None and offset_s >= selection.end_s:
                return sent
            if not selection.in_range(offset_s):
                continue
            key = selection.target_key(message)
            if key is None:
                continue
            if ticks is not None and clock_pub is not None:
                for tick_ns in ticks.due(message.log_time_ns):
                    if not pacer.wait(tick_ns, stop):
                        return sent
                    stamp = clock_pub.header(ticks.stamp_ns(tick_ns))
                    clock_pub.publish(Clock(header=stamp, real_time_factor=cfg.rate))
            if not pacer.wait(message.log_time_ns, stop):
                return sent
            if key not in topics:
                topics[key] = _publish_topic(key, bus.namespace)
            bus.put_raw(key, selection.payload(message), topics[key])
            sent += 1
    return sent


def run(bus: Bus, cfg: ReplayConfig, stop: threading.Event) -> None:
    if not cfg.files:
        raise RecordingError("no recording given: surrogate replay FILE [FILE...]")
    for path in cfg.files:
        _check(path)
    bus.ready()  # a publisher only: nothing to subscribe before its token goes up
    source_ns = cfg.recorded_namespace or recorded_namespace(cfg.files[0])
    selection = Selection(
        recorded_namespace=source_ns,
        target_namespace=bus.namespace,
        topics=tuple(cfg.topics),
        exclude=tuple(cfg.exclude),
        start_s=cfg.start,
        end_s=cfg.end or None,
        clock=cfg.recorded_clock,
        include_invalid=cfg.include_invalid,
    )
    clock_hz = synthesised_clock_hz(cfg, source_ns)
    pacer = Pacer(cfg.rate)
    # everything allocated so far (modules, schemas) leaves the collector's view: a full
    # collection over it takes ~30 ms and would delay a send by that much
    gc.collect()
    gc.freeze()
    if stop.wait(cfg.delay_s):
        return
    passes = 0
    scans: dict[Path, ScanResult] = {}
    sent = 0
    while not stop.is_set():
        began = time.monotonic()
        sent = play_once(bus, cfg, selection, pacer, stop, scans, clock_hz)
        passes += 1
        log.info(
            "pass %d: sent %d messages from %s/ to %s/ in %.2f s (latest send %.1f ms behind schedule)",
            passes,
            sent,
            source_ns,
            bus.namespace,
            time.monotonic() - began,
            pacer.max_lateness_s * 1e3,
        )
        if not cfg.loop or sent == 0:
            break
    cut = [(path, scan) for path, scan in scans.items() if scan.stopped_because]
    if cut:
        raise TruncatedRecording(
            f"sent {sent} messages in the last pass, but "
            + "; ".join(
                f"{path} is cut short after {describe_span(scan)} ({scan.stopped_because})" for path, scan in cut
            )
            + ": the rest was not replayed (`surrogate record --recover FILE` keeps what is intact)"
        )


def synthesised_clock_hz(cfg: ReplayConfig, recorded_ns: str) -> float:
    """The rate [Hz] at which to synthesise ``sim/clock``: ``--clock HZ`` unless the recorded
    clock is replayed (two clocks would contradict each other); 0: none."""
    if cfg.clock_hz <= 0:
        return 0.0
    clock_key = f"{recorded_ns}/{CLOCK_TOPIC}"
    if cfg.recorded_clock and any(clock_key in recorded_keys(path) for path in cfg.files):
        log.warning("the recording has its own %s: republishing that, --clock %g ignored", clock_key, cfg.clock_hz)
        return 0.0
    log.info("no recorded %s: publishing one at %g Hz from the recording's time", clock_key, cfg.clock_hz)
    return cfg.clock_hz


def _check(path: Path) -> None:
    try:
        check_recording(path)
    except NotARecording as exc:
        raise RecordingError(str(exc)) from None


def recording_file(text: str) -> Path:
    """argparse type of FILE: the file is checked while the flags are parsed, before the bus is
    opened, so a wrong path fails at once with the reason."""
    path = Path(text)
    try:
        check_recording(path)
    except NotARecording as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return path


def _arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", nargs="+", type=recording_file, metavar="FILE", help="MCAP recording(s) to play")
    parser.add_argument("--topics", action="append", metavar="GLOB", help="topic glob to replay (repeatable)")
    parser.add_argument(
        "--clock",
        dest="clock_hz",
        type=float,
        metavar="HZ",
        help="publish sim/clock at HZ from the recording's time if it has none (as ros2 bag play --clock)",
    )
    parser.add_argument(
        "--no-clock",
        dest="recorded_clock",
        action="store_const",
        const=False,
        help="do not republish the recorded sim/clock",
    )
    parser.add_argument(
        "--exclude",
        action="append",
        metavar="GLOB",
        help="topic glob not to replay (repeatable; default diag/*, the recorded heartbeats)",
    )


def main(argv: list[str] | None = None) -> int:
    sys.setswitchinterval(0.001)  # the sending thread wakes on time only if it gets the GIL at once
    try:
        # every recorded message goes back on the bus, latest keys too: replay is a bulk publisher
        return service_main(
            "replay", ReplayConfig, run, argv, description=__doc__, extra_arguments=_arguments, block_latest=True
        )
    except TruncatedRecording as exc:
        log.error("%s", exc)
        return EXIT_LOST_DATA
    except RecordingError as exc:
        log.error("%s", exc)
        return EXIT_NOT_A_RECORDING


if __name__ == "__main__":
    sys.exit(main())
