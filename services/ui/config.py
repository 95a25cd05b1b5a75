"""Configuration of the ``ui`` service (defaults in code, overridable by ``--flag``)."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, field_validator

from services.ui.flicker import FLICKER_MODES


class UiConfig(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    scenario: str = Field(
        default="compose/scenarios/bci_directions.yaml", description="scenario file with the stimuli on offer"
    )
    planner: bool = Field(
        default=False,
        description="offer what planner/state calls for (display, offer) instead of the scenario file's sets",
    )
    width: int = Field(default=640, gt=0, description="view width without a camera image [px]")
    height: int = Field(default=480, gt=0, description="view height without a camera image [px]")
    view_rate_hz: float = Field(default=15.0, gt=0, le=120, description="rate of ui/view [Hz of sim time]")
    stimuli_period_s: float = Field(
        default=1.0, gt=0, description="republish ui/stimuli this often even if unchanged [s of sim time]"
    )
    jpeg_quality: int = Field(default=80, ge=10, le=100, description="JPEG quality of ui/view")
    flicker_mode: str = Field(default="sinusoidal", description=f"one of {list(FLICKER_MODES)}")
    camera_timeout_s: float = Field(
        default=1.0, gt=0, description="use a plain background when the camera image is older [s]"
    )
    background_grey: int = Field(default=48, ge=0, le=255, description="grey level of the plain background")

    @field_validator("flicker_mode")
    @classmethod
    def _check_mode(cls, value: str) -> str:
        if value not in FLICKER_MODES:
            raise ValueError(f"flicker_mode {value!r} is not one of {list(FLICKER_MODES)}")
        return value
