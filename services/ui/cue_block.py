"""``surrogate cue-block``: the HMD during a calibration block, in place of ``surrogate ui``.

It offers the calibration stimuli (one per frequency, ids ``cal6``, ``cal8``, ... with seeded
phases; ``ui/stimuli``, re-sent once a second with the same stamp) and cues the user to look at
each in turn (``ui/cue``): after ``rest_before_s`` of rest, ``trials_per_class`` cues per stimulus
in a seeded shuffled order, each shown for ``cue_s`` and followed by 1-2 s of rest (a cue with no
stimulus), then a last cue with ``trial == n_trials`` ends the block. The schedule is the one
``surrogate ssvep calibrate`` synthesises in-process (:mod:`services.ssvep.calibration`): 6 trials
per class of ``allowance_s + epoch_s`` = 5 s. Cues are stamped with the sim time of the tick that
showed them; the recording of the block is fitted by ``surrogate ssvep calibrate --from FILE``.
Runs on sim time as a lockstep participant named ``ui`` (it is the ui of the calibration block).
"""

from __future__ import annotations

import logging
import math
import threading
from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from schemas.bci import CalibrationCue, Stimulus, StimulusSet
from services.bus_api import Bus
from services.runtime import service_main
from services.ticks import ticks

log = logging.getLogger("surrogate.cue_block")


@dataclass(frozen=True)
class Cue:
    at_s: float
    """Offset from the block's start [s]."""
    trial: int
    class_index: int | None
    """Index into the frequencies; ``None``: rest."""
    duration_s: float


def cue_schedule(seed: int, n_classes: int, trials_per_class: int, rest_before_s: float, cue_s: float) -> list[Cue]:
    """Cues and rests of one block, the last one ending it (``trial == n_trials``)."""
    rng = np.random.default_rng([seed, 0xC0E])
    order = rng.permutation(np.repeat(np.arange(n_classes), trials_per_class))
    cues, t = [], rest_before_s
    for trial, k in enumerate(order):
        t += float(rng.uniform(1.0, 2.0)) if trial else 0.0
        cues.append(Cue(t, trial, int(k), cue_s))
        t += cue_s
        cues.append(Cue(t, trial, None, 0.0))
    cues.append(Cue(t + 2.0, len(order), None, 0.0))
    return cues


class CueBlockConfig(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    seed: int = Field(0, description="seed of the cue order, rests and stimulus phases")
    frequencies: str = Field("6,8,9,10", description="stimulus frequencies [Hz], comma-separated")
    trials_per_class: int = Field(6, ge=1, description="cues per stimulus")
    rest_before_s: float = Field(10.0, ge=0, description="rest before the first cue [s]")
    cue_s: float = Field(5.0, gt=0, description="how long each cue lasts [s] (allowance + epoch)")
    set_id: int = Field(1, ge=0, description="set_id of the calibration stimuli")

    @field_validator("frequencies")
    @classmethod
    def _parse(cls, value: str) -> str:
        try:
            freqs = [float(f) for f in value.split(",") if f.strip()]
        except ValueError as exc:
            raise ValueError(f"--frequencies {value!r}: expected numbers like 6,8,9,10") from exc
        if not freqs or any(f <= 0 for f in freqs) or len(set(freqs)) != len(freqs):
            raise ValueError(f"--frequencies {value!r}: expected distinct positive frequencies")
        return value

    def frequencies_hz(self) -> list[float]:
        return [float(f) for f in self.frequencies.split(",") if f.strip()]


def calibration_stimuli(cfg: CueBlockConfig) -> list[Stimulus]:
    rng = np.random.default_rng([cfg.seed, 0xF1A5])
    return [
        Stimulus(
            id=f"cal{f:g}".replace(".", "_"),
            frequency_hz=f,
            phase_rad=float(rng.uniform(0, 2 * math.pi)),
            kind="action",
            target=f"calibrate {f:g} Hz",
        )
        for f in cfg.frequencies_hz()
    ]


def run(bus: Bus, cfg: CueBlockConfig, stop: threading.Event) -> None:
    stimuli = calibration_stimuli(cfg)
    schedule = cue_schedule(cfg.seed, len(stimuli), cfg.trials_per_class, cfg.rest_before_s, cfg.cue_s)
    n_trials = len(stimuli) * cfg.trials_per_class
    stimuli_pub, cue_pub = bus.publisher("ui/stimuli"), bus.publisher("ui/cue")
    start_ns: int | None = None
    last_offer_ns = 0
    pending = list(schedule)
    log.info("calibration block: %d cues of %.1f s over %s Hz", n_trials, cfg.cue_s, cfg.frequencies)
    for tick in ticks(bus, 0.01, stop, participant="ui"):
        if start_ns is None:
            start_ns = tick.stamp_ns
        if tick.stamp_ns - last_offer_ns >= 1_000_000_000 or last_offer_ns == 0:
            last_offer_ns = tick.stamp_ns
            stimuli_pub.publish(StimulusSet(header=stimuli_pub.header(start_ns), set_id=cfg.set_id, stimuli=stimuli))
        while pending and start_ns + round(pending[0].at_s * 1e9) <= tick.stamp_ns:
            cue = pending.pop(0)
            stimulus_id = "" if cue.class_index is None else stimuli[cue.class_index].id
            cue_pub.publish(
                CalibrationCue(
                    header=cue_pub.header(tick.stamp_ns),
                    set_id=cfg.set_id,
                    trial=cue.trial,
                    n_trials=n_trials,
                    stimulus_id=stimulus_id,
                    duration_s=cue.duration_s,
                )
            )
            if cue.trial == n_trials:
                log.info("calibration block over at sim time %.2f s", tick.stamp_s)
            elif stimulus_id:
                log.info("cue %d/%d: %s", cue.trial + 1, n_trials, stimulus_id)


def main(argv: list[str] | None = None) -> int:
    return service_main("ui", CueBlockConfig, run, argv, description=__doc__)


if __name__ == "__main__":
    import sys

    sys.exit(main())
