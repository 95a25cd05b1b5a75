"""``python -m services.experiments.clock_source``: a sim clock without the simulator.

Publishes ``sim/clock`` every ``--period-ms`` of sim time (10 ms by default), paced so sim time
runs at ``--rtf`` times wall time, so the BCI stack (ui, user, eeg, ssvep) can run without MuJoCo.
If the machine falls behind, late ticks are skipped rather than bunched: sim time never runs
ahead of ``rtf`` x wall time. Do not run it beside a running sim (two clocks would fight).

With ``--lockstep`` it is the lockstep master instead (as ``surrogate sim --lockstep`` is): every
tick follows the last, and the next tick leaves only when every participant due at this one has
answered (:mod:`services.lockstep`); ``--rtf`` is then the most it may go (0: as fast as the
participants allow), and ``--lockstep-wait-for ui,eeg,...`` holds the first tick until those
have joined.
"""

from __future__ import annotations

import logging
import sys
import threading
import time

from pydantic import BaseModel, ConfigDict, Field, model_validator

from schemas.robot import Clock
from services.bus_api import Bus
from services.lockstep import LockstepGate
from services.runtime import service_main
from services.sim.pacing import Pacer

log = logging.getLogger("surrogate.clock_source")


class ClockSourceConfig(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    rtf: float = Field(
        default=1.0, ge=0, le=100, description="real-time factor: sim seconds per wall second (0: lockstep only, max)"
    )
    period_ms: float = Field(default=10.0, gt=0, description="sim-time period of sim/clock [ms]")
    start_s: float = Field(default=0.0, ge=0, description="sim time of the first tick [s]")
    lockstep: bool = Field(default=False, description="be the lockstep master: wait for every participant's answer")
    lockstep_wait_for: str = Field(default="", description="comma-separated participants to wait for before tick 0")
    lockstep_timeout_s: float = Field(default=10.0, gt=0, description="wall seconds to wait for an answer")
    lockstep_start_timeout_s: float = Field(default=120.0, gt=0, description="wall seconds to wait for the named")
    duration_s: float = Field(default=0.0, ge=0, description="stop after this much sim time [s]; 0 = until stopped")

    @model_validator(mode="after")
    def _rtf_needs_lockstep(self) -> ClockSourceConfig:
        if self.rtf == 0 and not self.lockstep:
            raise ValueError("rtf 0 (as fast as possible) needs --lockstep: in real time the wall clock sets the pace")
        return self


def tick_stamp_ns(start_ns: int, period_ns: int, wall_elapsed_s: float, rtf: float) -> int:
    """Stamp of the latest tick due after ``wall_elapsed_s`` of wall time [ns] (ticks fall on the period grid)."""
    due = int(wall_elapsed_s * rtf * 1e9) // period_ns
    return start_ns + due * period_ns


def run_real_time(bus: Bus, cfg: ClockSourceConfig, stop: threading.Event) -> None:
    pub = bus.publisher("sim/clock")
    start_ns = int(cfg.start_s * 1e9)
    period_ns = int(cfg.period_ms * 1e6)
    wall_start = time.monotonic()
    last_ns = -1
    skipped = 0
    log.info("sim/clock every %.1f ms of sim time at rtf %.2f", cfg.period_ms, cfg.rtf)
    while not stop.is_set():
        stamp_ns = tick_stamp_ns(start_ns, period_ns, time.monotonic() - wall_start, cfg.rtf)
        if cfg.duration_s and stamp_ns - start_ns > cfg.duration_s * 1e9:
            break
        if stamp_ns > last_ns:
            if last_ns >= 0 and stamp_ns - last_ns > period_ns:
                skipped += (stamp_ns - last_ns) // period_ns - 1
            pub.publish(Clock(header=pub.header(stamp_ns, "world"), real_time_factor=cfg.rtf))
            last_ns = stamp_ns
        next_wall = wall_start + (last_ns - start_ns + period_ns) / (cfg.rtf * 1e9)
        stop.wait(max(0.0, next_wall - time.monotonic()))
    if skipped:
        log.info("skipped %d late ticks", skipped)


def run_lockstep(bus: Bus, cfg: ClockSourceConfig, stop: threading.Event) -> None:
    pub = bus.publisher("sim/clock")
    period_ns = int(cfg.period_ms * 1e6)
    gate = LockstepGate(bus, period_ns, cfg.lockstep_timeout_s)
    names = [n.strip() for n in cfg.lockstep_wait_for.split(",") if n.strip()]
    try:
        if names:
            log.info("lockstep: waiting for %s", ", ".join(names))
            missing = gate.wait_for_participants(names, stop, cfg.lockstep_start_timeout_s)
            if missing and not stop.is_set():
                log.error("lockstep participants %s did not appear within %g s", missing, cfg.lockstep_start_timeout_s)
                raise SystemExit(3)
        log.info(
            "lockstep master: sim/clock every %.1f ms of sim time, at most rtf %s", cfg.period_ms, cfg.rtf or "max"
        )
        pacer = Pacer(cfg.rtf)
        stamp_ns = int(cfg.start_s * 1e9)
        while not stop.is_set():
            if cfg.duration_s and stamp_ns - int(cfg.start_s * 1e9) > cfg.duration_s * 1e9:
                break
            pub.publish(Clock(header=pub.header(stamp_ns, "world"), real_time_factor=cfg.rtf or 1.0, lockstep=True))
            gate.wait(stamp_ns, stop)
            pacer.wait(stamp_ns * 1e-9)
            stamp_ns += period_ns
        log.info(
            "lockstep: %d ticks, %.1f s waiting, timeouts %s", gate.waits, gate.wait_s, dict(gate.timeouts) or "none"
        )
    finally:
        gate.close()


def run(bus: Bus, cfg: ClockSourceConfig, stop: threading.Event) -> None:
    bus.ready()
    (run_lockstep if cfg.lockstep else run_real_time)(bus, cfg, stop)


def main(argv: list[str] | None = None) -> int:
    return service_main("clock_source", ClockSourceConfig, run, argv, description=__doc__)


if __name__ == "__main__":
    sys.exit(main())
