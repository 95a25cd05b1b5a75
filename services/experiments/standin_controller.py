"""``python -m services.experiments.standin_controller --group head``: a 200 Hz stand-in limb controller.

Until the human-like controllers exist, this is what closes a loop through the simulator: every
tick (5 ms of sim time) it reads the newest ``sim/joint_states`` and sends ``cmd/joints/<group>``
tracking a sinusoid about the home posture, with a proportional correction on the measured
position, so its commands depend on what the sim did (a closed loop, not a playback). Each
command carries the stamp of the state it answers, so the sim can tell how late it was applied.
It is a lockstep participant (``standin_<group>``): in lockstep the sim waits for it every tick.
Used by the determinism test and ``benchmarks/sim_rate.py``.
"""

from __future__ import annotations

import math
import sys
import threading

from pydantic import BaseModel, ConfigDict, Field, field_validator

from schemas.robot import LIMB_GROUPS, JointCommand, JointState
from services.bus_api import Bus
from services.runtime import service_main
from services.ticks import ticks
from sim.joints import HOME_POSTURE, LIMB_JOINTS


class StandinConfig(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    group: str = Field(default="head", description=f"limb group: one of {list(LIMB_GROUPS)}")
    amplitude_rad: float = Field(default=0.15, ge=0, le=0.5, description="sinusoid amplitude about home [rad]")
    frequency_hz: float = Field(default=0.5, gt=0, le=5, description="sinusoid frequency [Hz]")
    gain: float = Field(default=0.5, ge=0, le=2, description="proportional correction on the tracking error")
    period_s: float = Field(default=0.005, gt=0, description="loop period [s of sim time]")

    @field_validator("group")
    @classmethod
    def _known_group(cls, value: str) -> str:
        if value not in LIMB_GROUPS or value == "legs":
            raise ValueError(f"group {value!r}: choose one of {[g for g in LIMB_GROUPS if g != 'legs']}")
        return value


def targets(cfg: StandinConfig, joints: tuple[str, ...], stamp_s: float, measured: dict[str, float]) -> list[float]:
    """Position targets [rad]: the sinusoid one tick ahead plus ``gain`` times the tracking error."""
    out = []
    for i, name in enumerate(joints):
        phase = 2 * math.pi * cfg.frequency_hz * stamp_s + i * 0.7
        desired = HOME_POSTURE.get(name, 0.0) + cfg.amplitude_rad * math.sin(phase)
        error = desired - measured.get(name, desired)
        out.append(desired + cfg.gain * error)
    return out


def run(bus: Bus, cfg: StandinConfig, stop: threading.Event) -> None:
    joints = LIMB_JOINTS[cfg.group]  # type: ignore[index]
    states = bus.subscribe("sim/joint_states")
    pub = bus.publisher("cmd/joints/{group}", cfg.group)
    try:
        for _ in ticks(bus, cfg.period_s, stop, participant=f"standin_{cfg.group}"):
            item = states.latest()
            if item is None:
                continue
            state = item.message
            assert isinstance(state, JointState)
            stamp = state.header.stamp_ns
            position = targets(cfg, joints, stamp * 1e-9, state.as_dict())
            pub.publish(JointCommand(header=pub.header(stamp), group=cfg.group, name=list(joints), position=position))  # type: ignore[arg-type]
    finally:
        states.close()


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    group = next((args[i + 1] for i, a in enumerate(args[:-1]) if a == "--group"), "head")
    return service_main(f"standin_{group}", StandinConfig, run, args, description=__doc__)


if __name__ == "__main__":
    sys.exit(main())
