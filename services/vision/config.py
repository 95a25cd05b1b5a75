"""The vision service's settings (``surrogate vision`` flags): rate, detectors, the heavy detectors'
lockstep latency, carry and niceness, SLAM, the object memory's drift."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class VisionConfig(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    rate_hz: float = Field(default=15.0, gt=0, description="ticks per second of sim time (the camera's rate)")
    participant: str = Field(default="vision", pattern=r"^[a-z0-9_]+$", description="lockstep participant name")
    detectors: str = Field(
        default="marker,can,forearm", description="comma-separated detector names (services/vision/detectors.py)"
    )
    heavy_latency_frames: int = Field(
        default=3, ge=1, description="lockstep: a heavy detector's result is taken this many frames after its frame"
    )
    carry_s: float = Field(
        default=1.0, ge=0, description="a heavy detector's last result is reported in later frames for this long [s]"
    )
    heavy_nice: int = Field(
        default=5, ge=0, le=19, description="scheduling niceness added to the heavy detectors' threads"
    )
    slam: bool = Field(
        default=True, description="RGB-D SLAM; --no-slam: the camera pose from odometry and encoders only"
    )
    memory_drift_m_per_sqrt_s: float = Field(
        default=0.002, ge=0, description="memorised position σ growth while unseen"
    )
