"""``surrogate walking --planar``: the planner's velocity requests, executed one walking step at a time.

Subscribes ``planner/base_velocity``; every tick (``ticks(bus, 0.05, stop, participant="walking")``,
a lockstep participant) passes the newest requests through :class:`~.planar.PlanarWalker` (the
0.7 s step gate of seed 001) and publishes the command in force on ``cmd/base_velocity`` when it
changes and once per step. It drives the sim's planar base (``surrogate sim --base-mode planar``):
the stand-in until a walking pattern generator with leg joints exists (``--planar`` is required
so that nobody mistakes it for one).
"""

from __future__ import annotations

import logging
import sys
import threading

from pydantic import BaseModel, ConfigDict, Field, field_validator

from schemas.robot import BaseVelocity
from services.bus_api import Bus
from services.planner.step_gate import STEP_PERIOD_S
from services.runtime import service_main
from services.ticks import ticks
from services.walking.planar import PlanarWalker

log = logging.getLogger("surrogate.walking")


class WalkingConfig(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    planar: bool = Field(
        default=False, validate_default=True, description="drive the sim's planar base (the only mode built so far)"
    )
    step_period_s: float = Field(
        default=STEP_PERIOD_S, gt=0, description="walking step dt: requests wait for its end [s]"
    )
    request_timeout_s: float = Field(
        default=3 * STEP_PERIOD_S, gt=0, description="no request for this long: stop at the step's end [s]"
    )
    period_s: float = Field(default=0.05, gt=0, le=0.1, description="loop period [s of sim time]")

    @field_validator("planar")
    @classmethod
    def _planar_only(cls, value: bool) -> bool:
        if not value:
            raise ValueError("only --planar is built: the walking pattern generator with leg joints does not exist yet")
        return value


def run(bus: Bus, cfg: WalkingConfig, stop: threading.Event) -> None:
    walker = PlanarWalker(cfg.step_period_s, cfg.request_timeout_s)
    requests = bus.subscribe("planner/base_velocity")
    command_pub = bus.publisher("cmd/base_velocity")
    next_repeat_s = 0.0
    try:
        for tick in ticks(bus, cfg.period_s, stop, participant="walking"):
            now_s = tick.stamp_s
            for item in requests.drain():
                msg = item.message
                assert isinstance(msg, BaseVelocity)
                asked = walker.request(msg.linear_mps, msg.angular_radps, now_s)
                if (asked.v_mps, asked.w_rps) != (msg.linear_mps, msg.angular_radps):
                    log.warning("request v %.4f m/s, w %.4f rad/s outside the walk's bounds: using v %.4f, w %.4f",
                                msg.linear_mps, msg.angular_radps, asked.v_mps, asked.w_rps)  # fmt: skip
            out = walker.step(now_s)
            if out.note:
                log.warning("%s", out.note)
            if out.changed or now_s >= next_repeat_s:
                if out.changed:
                    log.info(
                        "step boundary %.2f s: v %.3f m/s, w %.3f rad/s", now_s, out.command.v_mps, out.command.w_rps
                    )
                command_pub.publish(BaseVelocity(header=command_pub.header(tick.stamp_ns, "base"),
                                                 linear_mps=out.command.v_mps, angular_radps=out.command.w_rps))  # fmt: skip
                next_repeat_s = now_s + cfg.step_period_s
    finally:
        requests.close()


def main(argv: list[str] | None = None) -> int:
    return service_main("walking", WalkingConfig, run, argv, description=__doc__)


if __name__ == "__main__":
    sys.exit(main())
