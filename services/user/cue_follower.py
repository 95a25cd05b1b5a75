"""``surrogate cue-follower``: the simulated user during a calibration block, in place of
``surrogate user``: looks at each cued stimulus (``ui/cue``) after a human gaze shift and rests
when the cue ends, publishing what it attends on ``user/attention`` (ground truth the EEG
synthesizer turns into SSVEP). The gaze shift is drawn per cue, 0.5 ± 0.1 s clipped to
0.2-0.85 s (seeded), as in the in-process calibration (:mod:`services.ssvep.calibration`).
"""

from __future__ import annotations

import logging
import threading

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from schemas.base import Message
from schemas.bci import Attention, CalibrationCue, StimulusSet
from services.bus_api import Bus
from services.runtime import service_main
from services.subscription import Received
from services.ticks import ticks

log = logging.getLogger("surrogate.cue_follower")


class CueFollowerConfig(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    seed: int = Field(0, description="seed of the gaze shifts")
    gaze_shift_s: float = Field(0.5, ge=0, description="mean cue-to-gaze delay [s]")


def run(bus: Bus, cfg: CueFollowerConfig, stop: threading.Event) -> None:
    rng = np.random.default_rng([cfg.seed, 0x6A2E])
    lock = threading.Lock()
    frequencies: dict[str, float] = {}
    due: list[tuple[int, int, str]] = []  # (sim time [ns], set_id, stimulus_id) to attend
    attention = bus.publisher("user/attention")

    def on_stimuli(item: Received[Message]) -> None:
        assert isinstance(item.message, StimulusSet)
        with lock:
            frequencies.update({s.id: s.frequency_hz for s in item.message.stimuli})

    def on_cue(item: Received[Message]) -> None:
        cue = item.message
        assert isinstance(cue, CalibrationCue)
        shift = float(np.clip(rng.normal(cfg.gaze_shift_s, 0.1), 0.2, 0.85)) if cue.stimulus_id else 0.0
        with lock:
            due.append((cue.header.stamp_ns + round(shift * 1e9), cue.set_id, cue.stimulus_id))

    subs = [bus.subscribe("ui/stimuli", callback=on_stimuli), bus.subscribe("ui/cue", callback=on_cue)]
    try:
        for tick in ticks(bus, 0.01, stop, participant="user"):
            with lock:
                ready = [d for d in due if d[0] <= tick.stamp_ns]
                due[:] = [d for d in due if d[0] > tick.stamp_ns]
                freqs = dict(frequencies)
            for at_ns, set_id, stimulus_id in ready:
                attention.publish(
                    Attention(
                        header=attention.header(at_ns),
                        set_id=set_id,
                        stimulus_id=stimulus_id,
                        frequency_hz=freqs.get(stimulus_id, 0.0),
                        intention=f"calibration: look at {stimulus_id}" if stimulus_id else "calibration: rest",
                    )
                )
    finally:
        for sub in subs:
            sub.close()


def main(argv: list[str] | None = None) -> int:
    return service_main("user", CueFollowerConfig, run, argv, description=__doc__, role="user_standin")


if __name__ == "__main__":
    import sys

    sys.exit(main())
