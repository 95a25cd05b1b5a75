"""Configuration of the sim service (every field is also a ``--flag``)."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, field_validator

from sim import layout as L
from sim.robot import BASE_MODES


class SimConfig(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    rtf: float = Field(default=1.0, ge=0.0, description="real-time factor to pace at; 0 = as fast as possible")
    base_mode: str = Field(default="free", description="free (standing, must balance) or planar (unicycle base)")
    robot_x: float = Field(default=L.ROBOT_START.x, description="start position x [m] (world)")
    robot_y: float = Field(default=L.ROBOT_START.y, description="start position y [m] (world)")
    robot_yaw: float = Field(default=L.ROBOT_START.yaw, description="start heading [rad] (world)")
    user_x: float = Field(default=L.USER_SEAT.x, description="the seated user's chair x [m] (world)")
    user_y: float = Field(default=L.USER_SEAT.y, description="the seated user's chair y [m] (world)")
    user_yaw: float = Field(default=L.USER_SEAT.yaw, description="the way the seated user faces [rad] (world)")
    timestep_s: float = Field(default=0.0025, ge=0.001, le=0.005, description="physics step [s]")
    state_rate_hz: float = Field(
        default=200.0, gt=0, description="joint states, wrist wrenches and sim/clock (one tick each) [Hz]"
    )
    tf_rate_hz: float = Field(default=50.0, gt=0, description="sim/tf, sim/odom and truth/* [Hz]")
    grasp_rate_hz: float = Field(default=10.0, gt=0, description="sim/grasp/* [Hz]")
    camera: bool = Field(default=True, description="publish sim/state for `surrogate camera` to render")
    camera_rate_hz: float = Field(
        default=15.0, gt=0, description="sim/state (so the head camera's frames) [Hz of sim time]"
    )
    grasp_force_threshold_n: float = Field(default=1.0, gt=0, description="contact force that closes an armed hand [N]")
    lockstep: bool = Field(
        default=False,
        description="step past a tick only when every lockstep participant has answered it (deterministic runs)",
    )
    lockstep_wait_for: str = Field(
        default="", description="comma-separated participants to wait for before the first tick (lockstep)"
    )
    lockstep_timeout_s: float = Field(
        default=10.0, gt=0, description="wall seconds to wait for an answer before stepping on (logged, counted)"
    )
    lockstep_start_timeout_s: float = Field(
        default=120.0, gt=0, description="wall seconds to wait for --lockstep-wait-for before giving up"
    )
    stats_out: str = Field(
        default="", description="write the run's statistics (command lag, lockstep waits) as JSON here at exit"
    )
    answer_window: float = Field(
        default=0.5,
        ge=0.0,
        le=1.0,
        description="real time: the next step waits at least this fraction of a state period (wall time) after "
        "the joint states went out, so a state that left late still gets that long for its answers",
    )
    cpu_slice_ms: float = Field(
        default=0.0,
        ge=0.0,
        le=100.0,
        description="ask the kernel for this time slice [ms] (EEVDF, Linux 6.12+), so the loop preempts "
        "CPU-bound processes when it wakes; 0 = the kernel's default",
    )
    tick_timing_out: str = Field(
        default="",
        description="write per-state-period wall timing of the loop (wake-up lateness, run-queue wait, "
        "physics, publish) as JSON here at exit",
    )
    duration_s: float = Field(
        default=0.0, ge=0.0, description="stop after this much sim time [s]; 0 = run until stopped"
    )

    @field_validator("base_mode")
    @classmethod
    def _check_mode(cls, value: str) -> str:
        if value not in BASE_MODES:
            raise ValueError(f"base_mode {value!r} is not one of {list(BASE_MODES)}")
        return value
