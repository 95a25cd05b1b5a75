"""``python -m services.experiments.base_path_driver --moves "hold 3, turn -1.571, walk 1.0"``:
drives the planar base along a scripted path (:mod:`.base_path`) on sim time, publishing
``cmd/base_velocity`` every tick (standing in for the walking controller, as the experiment's
own actuator). A lockstep participant (``base_path``)."""

from __future__ import annotations

import sys
import threading

from pydantic import BaseModel, ConfigDict, Field

from schemas.robot import BaseVelocity
from services.bus_api import Bus
from services.experiments.base_path import command_at, segments_for
from services.runtime import service_main
from services.ticks import ticks


class DriverConfig(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    moves: str = Field(default="hold 1", description="comma-separated moves: 'hold S', 'walk M', 'turn RAD'")
    speed_mps: float = Field(default=0.1, gt=0, le=0.5, description="walking speed [m/s] (the sim clamps to 0.1)")
    turn_radps: float = Field(default=0.15, gt=0, le=1.0, description="turn rate [rad/s] (the sim clamps to 0.15)")
    start_s: float = Field(default=0.0, ge=0, description="sim time the path starts at [s]")
    period_s: float = Field(default=0.02, gt=0)


def parse_moves(text: str) -> list[tuple[str, float]]:
    moves = []
    for part in (p.strip() for p in text.split(",") if p.strip()):
        words = part.split()
        if len(words) != 2:
            raise ValueError(f"move {part!r}: expected 'KIND AMOUNT' (hold S, walk M, turn RAD)")
        moves.append((words[0], float(words[1])))
    return moves


def run(bus: Bus, cfg: DriverConfig, stop: threading.Event) -> None:
    segments = segments_for(parse_moves(cfg.moves), cfg.speed_mps, cfg.turn_radps)
    pub = bus.publisher("cmd/base_velocity")
    for tick in ticks(bus, cfg.period_s, stop, participant="base_path"):
        v, w = command_at(segments, tick.stamp_s - cfg.start_s)
        pub.publish(BaseVelocity(header=pub.header(tick.stamp_ns), linear_mps=v, angular_radps=w))


def main(argv: list[str] | None = None) -> int:
    return service_main("base_path", DriverConfig, run, argv, description=__doc__)


if __name__ == "__main__":
    sys.exit(main())
