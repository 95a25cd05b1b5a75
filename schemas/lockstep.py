"""Lockstep: a participant's answer to the tick it consumed (``docs/architecture.md#lockstep``)."""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from schemas.base import Stamped


class LockstepAck(Stamped):
    """``participant`` has finished the tick stamped ``header.stamp_ns``: everything it publishes
    in answer to that tick was published before this message, on the same session.

    ``period_ns`` is the participant's loop period: it answers the first tick at or after every
    multiple of it (``services.lockstep.on_grid``). The master (the sim, or the clock source)
    learns participants from their liveliness tokens (``<ns>/lockstep/<participant>``) and waits,
    before it steps past a tick on a participant's grid, for that participant's ack of the tick.
    """

    participant: Annotated[str, Field(pattern=r"^[a-z0-9_]+$")]
    period_ns: Annotated[int, Field(gt=0)]
