"""Configuration of the ``user`` service (defaults in code, overridable by ``--flag``)."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, field_validator

from services.user.goal import check_goal


class UserConfig(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    scenario: str = Field(default="compose/scenarios/bci_directions.yaml", description="scenario file with the script")
    seed: int = Field(default=0, ge=0, description="seed of the gaze-shift jitter")
    gaze_shift_s: float = Field(default=0.5, ge=0, description="mean gaze-shift delay [s]")
    gaze_jitter_s: float = Field(default=0.1, ge=0, description="standard deviation of the gaze-shift delay [s]")
    max_dwell_s: float = Field(default=6.0, gt=0, description="give up on a command after dwelling this long [s]")
    reaction_s: float = Field(default=0.3, ge=0, description="time to look away once the command is recognised [s]")
    between_commands_s: float = Field(default=1.0, ge=0, description="look away this long between commands [s]")
    target_wait_s: float = Field(default=5.0, gt=0, description="skip a step whose stimulus is not on offer after [s]")
    look_away_on_intent: bool = Field(default=True, description="stop dwelling when the decoder selects the stimulus")
    publish_rate_hz: float = Field(default=10.0, gt=0, description="rate of user/attention besides changes [Hz]")
    keys: bool = Field(default=False, description="keyboard mode: attend stimuli with keys 1-9, 0 rests")
    exit_when_done: bool = Field(default=False, description="exit once the script is finished")
    goal: str = Field(
        default="",
        description="pursue a goal instead of the script: drink or raise-arm (attends what serves it, steers "
        "the robot towards itself from ground truth)",
    )
    late_rate: float = Field(default=0.0, ge=0, le=1, description="goal mode: share of commands fixated late")
    late_s: float = Field(default=2.0, ge=0, description="goal mode: how late a late fixation arrives [s]")
    wrong_rate: float = Field(default=0.0, ge=0, le=1, description="goal mode: share of commands first fixated wrong")
    wrong_fixation_s: float = Field(default=1.0, ge=0, description="goal mode: how long a wrong fixation lasts [s]")
    stop_within_m: float = Field(default=1.3, gt=0, description="goal mode: stop the robot this close to oneself [m]")
    start_delay_s: float = Field(
        default=0.0, ge=0, description="sim time to wait after the first stimuli before the script starts [s]"
    )

    @field_validator("goal")
    @classmethod
    def _known_goal(cls, value: str) -> str:
        return check_goal(value) if value else value
