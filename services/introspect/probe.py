"""``surrogate probe``: the smallest real service. It declares its liveliness token
``<ns>/health/probe`` and publishes its heartbeat ``diag/probe`` once a second, nothing else.

Stack files use it to check the backbone end to end (router → token → recorder); tests use
``--exit-after`` to exercise restart policies with a real process.
"""

from __future__ import annotations

import sys
import threading

from pydantic import BaseModel, ConfigDict, Field

from services.bus_api import Bus
from services.runtime import service_main


class ProbeConfig(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    exit_after_s: float = Field(
        default=0.0, ge=0, description="exit by itself after this many seconds (0: run until stopped)"
    )
    exit_code: int = Field(default=1, ge=0, le=255, description="exit code used with --exit-after-s")


class ProbeExit(SystemExit):
    pass


def run(bus: Bus, cfg: ProbeConfig, stop: threading.Event) -> None:
    bus.ready()
    if cfg.exit_after_s > 0:
        if not stop.wait(cfg.exit_after_s):
            raise ProbeExit(cfg.exit_code)
        return
    stop.wait()


def main(argv: list[str] | None = None) -> int:
    try:
        return service_main("probe", ProbeConfig, run, argv, description=__doc__)
    except ProbeExit as exc:
        return int(exc.code or 0)


if __name__ == "__main__":
    sys.exit(main())
