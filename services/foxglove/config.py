"""``surrogate foxglove``'s configuration (flags and environment override these defaults)."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

from sim.icub import DEFAULT_ROBOT


class FoxgloveConfig(BaseModel):
    """Where the bridge listens and how much it keeps for slow clients."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    host: str = Field(default="127.0.0.1", description="address to listen on (0.0.0.0: every interface)")
    port: int = Field(default=8765, ge=0, le=65535, description="Foxglove WebSocket port (0: any free port)")
    assets_port: int = Field(
        default=8766,
        ge=0,
        le=65535,
        description="HTTP port serving the iCub URDF and meshes, for recordings too (0: none)",
    )
    backlog: int = Field(
        default=256,
        ge=8,
        description="messages queued per client; a client that stops reading loses its oldest beyond this",
    )
    max_image_rate_hz: float = Field(
        default=30.0, ge=0, description="images forwarded per key and second at most (0: every one)"
    )
    depth: int = Field(default=64, ge=1, description="samples per key kept between bus and server (images keep 1)")
    forward_delay_ms: float = Field(
        default=1.0,
        ge=0,
        le=100,
        description="wait after a sample arrives before forwarding it, so the bus's own subscribers go first (ms)",
    )
    nice: int = Field(
        default=10,
        ge=0,
        le=19,
        description="niceness added to every thread of the bridge: a viewer yields the CPU to the control loop (0: none)",
    )
    robot: str = Field(default=DEFAULT_ROBOT, description="icub-models robot whose URDF is served")
