"""Helper for ``tests/test_calibration_over_the_wire.py`` and ``benchmarks/calibration_paths.py``
(not a test module): one cued calibration block over the wire, recorded.

``surrogate cue-block`` cues, ``surrogate cue-follower`` looks, ``surrogate record`` records and
the EEG comes from the synthesizer on the bus, or (``via_lsl``) from the synthesizer in the
namespace ``amp`` streamed out by ``surrogate lsl-out`` and in again by ``surrogate eeg --source
lsl`` (an amplifier's path; the amplifier's synthesizer sees what the user sees: ``ui/stimuli``
and ``user/attention`` are relayed to it). The caller's thread drives ``sim/clock`` at ``pace``
times real time (both namespaces) until the block's last cue. Every process is real, on the
router of ``bus_config``; LSL stays on loopback when ``tests/lsl_loopback.py`` is imported first.
"""

from __future__ import annotations

import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from schemas.base import Message
from schemas.bci import CalibrationCue, EegChunk
from schemas.robot import Clock
from services.bus import open_bus
from services.config import BusConfig
from services.ssvep.calibration import CALIBRATION_SESSION_OFFSET
from services.subscription import Received

REPO = Path(__file__).resolve().parents[1]
AMP = "amp"
"""The namespace of the "amplifier" (synthesizer + lsl-out) on the LSL path."""
N_CLASSES = 4


@dataclass(frozen=True)
class CueBlock:
    """What one block is: whose EEG, which cue order, how many cues, how fast."""

    subject_seed: int
    block_seed: int
    """Seed of the cue order (``cue-block``) and of the follower's gaze (``cue-follower``)."""
    trials_per_class: int
    via_lsl: bool = False
    pace: float = 6.0
    """Sim seconds per wall second of the clock the caller drives."""
    rest_before_s: float | None = None
    """``cue-block --rest-before-s`` (``None``: its default)."""
    start_timeout_s: float = 90.0
    end_timeout_s: float = 150.0

    @property
    def n_trials(self) -> int:
        return N_CLASSES * self.trials_per_class


@dataclass
class BlockRun:
    """What a block left: its recording, its cues, and the EEG chunks' stamps seen on either side."""

    recording: Path
    cues: list[CalibrationCue] = field(default_factory=list)
    stamps_ns: dict[str, dict[int, int]] = field(default_factory=lambda: {"main": {}, AMP: {}})
    """Per side (``main``, ``amp``): each chunk's first sample -> its header stamp [ns]."""

    def stamp_errors_s(self) -> list[float]:
        """Via LSL: the sim-time stamp of each sample through LSL minus at the source [s]."""
        common = sorted(set(self.stamps_ns["main"]) & set(self.stamps_ns[AMP]))
        return [(self.stamps_ns["main"][k] - self.stamps_ns[AMP][k]) * 1e-9 for k in common]


def surrogate(*args: str) -> list[str]:
    return [sys.executable, "-m", "services.cli", *args]


def _keeper(store: dict[int, int]) -> Callable[[Received[Message]], None]:
    def keep(item: Received[Message]) -> None:
        if isinstance(item.message, EegChunk):
            store[item.message.first_sample] = item.message.header.stamp_ns

    return keep


def _relay(pub: Any) -> Callable[[Received[Message]], None]:
    def relay(item: Received[Message]) -> None:
        pub.publish(item.message)

    return relay


def record_cue_block(
    block: CueBlock, bus_config: BusConfig, env: dict[str, str], run_dir: Path, recording: Path
) -> BlockRun:
    """Run ``block`` into ``recording`` (logs beside it in ``run_dir``); raises ``RuntimeError``
    naming what did not come up, died or did not end."""
    synth = ["eeg", "--subject-seed", str(block.subject_seed)]
    synth += ["--session-seed", str(block.subject_seed + CALIBRATION_SESSION_OFFSET)]
    cue_args = ["cue-block", "--seed", str(block.block_seed), "--trials-per-class", str(block.trials_per_class)]
    if block.rest_before_s is not None:
        cue_args += ["--rest-before-s", str(block.rest_before_s)]
    main = {
        "recorder": ["record", "--out", str(recording)],
        "ui": cue_args,
        "user": ["cue-follower", "--seed", str(block.block_seed)],
        "eeg": ["eeg", "--source", "lsl", "--stream", f"{AMP}-eeg"] if block.via_lsl else synth,
    }
    amp = {"lsl_out": ["lsl-out", "--name-prefix", AMP], "eeg": synth} if block.via_lsl else {}
    run = BlockRun(recording)
    procs: list[subprocess.Popen[bytes]] = []
    logs = []

    def start(name: str, args: list[str], namespace: str = "") -> None:
        log = (run_dir / f"{recording.stem}_{namespace or 'main'}_{name}.log").open("w")
        logs.append(log)
        extra = ["--namespace", namespace] if namespace else []
        procs.append(
            subprocess.Popen(surrogate(*args, *extra), cwd=REPO, env=env, stdout=log, stderr=subprocess.STDOUT)
        )

    bus = open_bus(bus_config)
    amp_bus = open_bus(bus_config.model_copy(update={"namespace": AMP})) if block.via_lsl else None

    def keep_cue(item: Received[Message]) -> None:
        if isinstance(item.message, CalibrationCue):
            run.cues.append(item.message)

    subs = [
        bus.subscribe("ui/cue", callback=keep_cue),
        bus.subscribe("bci/eeg", callback=_keeper(run.stamps_ns["main"])),
    ]
    clocks = [bus.publisher("sim/clock")]
    if amp_bus is not None:
        for key in ("ui/stimuli", "user/attention"):
            subs.append(bus.subscribe(key, callback=_relay(amp_bus.publisher(key))))
        subs.append(amp_bus.subscribe("bci/eeg", callback=_keeper(run.stamps_ns[AMP])))
        clocks.append(amp_bus.publisher("sim/clock"))
    stop = threading.Event()

    def run_clock() -> None:
        now = 1_000_000_000
        while not stop.is_set():
            now += 10_000_000
            for pub in clocks:
                pub.publish(Clock(header=pub.header(now), real_time_factor=block.pace))
            time.sleep(0.01 / block.pace)

    clock_thread = threading.Thread(target=run_clock, daemon=True)

    def wait_alive(on_bus: Any, names: set[str], tick: Any = None) -> None:
        deadline = time.monotonic() + block.start_timeout_s
        while not names <= on_bus.alive_services():
            if any(p.poll() is not None for p in procs):
                raise RuntimeError(f"a service exited while starting (logs in {run_dir})")
            if time.monotonic() > deadline:
                raise RuntimeError(f"{names - on_bus.alive_services()} did not come up (logs in {run_dir})")
            if tick is not None:  # lsl-out creates its streams once the sim clock runs: one reading
                tick.publish(Clock(header=tick.header(1_000_000_000), real_time_factor=block.pace))
            time.sleep(0.2)

    try:
        for name, args in amp.items():
            start(name, args, AMP)
        if amp_bus is not None:
            wait_alive(amp_bus, set(amp), clocks[1])
        for name, args in main.items():
            start(name, args)
        wait_alive(bus, set(main))
        time.sleep(1.0)  # the recorder's subscriptions
        clock_thread.start()
        deadline = time.monotonic() + block.end_timeout_s
        while not any(c.trial == block.n_trials for c in run.cues):
            if time.monotonic() > deadline:
                raise RuntimeError(f"the block did not end ({len(run.cues)} cues; logs in {run_dir})")
            if any(p.poll() is not None for p in procs):
                raise RuntimeError(f"a service died during the block (logs in {run_dir})")
            time.sleep(0.2)
        time.sleep(0.5)
    finally:
        stop.set()
        if clock_thread.is_alive():  # no publishing while the bus closes
            clock_thread.join(timeout=5)
        for sub in subs:
            sub.close()
        bus.close()
        if amp_bus is not None:
            amp_bus.close()
        for proc in reversed(procs):  # the recorder last
            proc.terminate()
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        for log in logs:
            log.close()
    return run
