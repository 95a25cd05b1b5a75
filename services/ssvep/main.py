"""``surrogate ssvep``: decode SSVEP from ``bci/eeg`` into ``bci/scores`` and ``bci/intent``.

Subscribes ``bci/eeg`` and ``ui/stimuli``; every ``hop_s`` of EEG it classifies the last
``window_s`` with filter-bank CCA (or CCA; or with ``--decoder etrca --model PATH`` the calibrated
ensemble TRCA, windows of the model's length aligned to each stimulus's phase; or with
``--decoder etrca+fbcca --model PATH`` both on the same window, their rest z-scores summed;
``tdca`` and ``tdca+fbcca`` the same with a TDCA model) and publishes the per-stimulus scores; it publishes an
intent only when :class:`services.ssvep.decision.DecisionRule` is confident. The first
``rest_calibration_s`` of EEG calibrate the per-class normalisation: the user should rest then.
Every dropped chunk and every reset is logged with its reason; the service keeps running.

``surrogate ssvep calibrate --subject-seed N [--method tdca] --out PATH.npz`` runs the cued
calibration block (:mod:`services.ssvep.calibration`) and writes the eTRCA or TDCA model
(:mod:`services.ssvep.model_file`); that command is :mod:`services.ssvep.calibrate_command`.
"""

from __future__ import annotations

import logging
import threading

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from schemas.base import Message
from schemas.bci import EegChunk, Intent, SsvepScores, Stimulus, StimulusSet
from services.bus_api import Bus
from services.eeg.stimuli import timings_from_set
from services.runtime import service_main
from services.ssvep.decision import DEFAULT_RULES, DecisionConfig
from services.ssvep.model_file import ModelFileError, load_model, model_method
from services.ssvep.online import (
    CALIBRATED_DECODERS,
    DEFAULT_REST_REFIT_S,
    ONLINE_DECODERS,
    Chunk,
    OnlineDecoder,
    OnlineDecoderConfig,
    WindowResult,
    calibration_method,
)
from services.subscription import Received
from services.ticks import ticks

log = logging.getLogger("surrogate.ssvep")
LOOP_PERIOD_S = 0.01
"""The loop decodes what arrived every 10 ms of sim time (EEG comes in chunks of 125 ms)."""
_DEFAULTS = OnlineDecoderConfig()


def _per_decoder(attr: str) -> str:
    return ", ".join(f"{name} {getattr(rule, attr)}" for name, rule in DEFAULT_RULES.items())


class SsvepConfig(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    decoder: str = Field(_DEFAULTS.decoder, description=f"one of {list(ONLINE_DECODERS)}")
    window_s: float = Field(_DEFAULTS.window_s, gt=0, description="decoded window length [s]")
    hop_s: float = Field(_DEFAULTS.hop_s, gt=0, description="time between decoded windows [s]")
    n_harmonics: int = Field(_DEFAULTS.n_harmonics, ge=1, description="harmonics in the CCA references")
    rest_calibration_s: float = Field(
        _DEFAULTS.rest_calibration_s, gt=0, description="initial rest used to normalise scores [s]"
    )
    rest_refit_s: float | None = Field(
        None,
        ge=0,
        description="refit the rest statistics every this many seconds on the last --rest-history-s (0: keep "
        "the first fit); default per decoder: " + ", ".join(f"{k} {v:g}" for k, v in DEFAULT_REST_REFIT_S.items()),
    )
    rest_history_s: float = Field(
        _DEFAULTS.rest_history_s, gt=0, description="windows the rest statistics are refitted on [s]"
    )
    model: str = Field(
        "",
        description="calibrated decoders (etrca, tdca, etrca+fbcca, tdca+fbcca): model file from `surrogate ssvep calibrate` (sets the window length)",
    )
    threshold_z: float | None = Field(
        None, description=f"z-score a window needs to vote; default per decoder: {_per_decoder('threshold_z')}"
    )
    margin_z: float | None = Field(
        None,
        ge=0,
        description=f"lead over the runner-up a window needs to vote; default per decoder: {_per_decoder('margin_z')}",
    )
    agreeing_windows: int | None = Field(
        None,
        ge=1,
        description=f"consecutive agreeing votes for a command; default per decoder: {_per_decoder('agreeing_windows')}",
    )
    dead_time_s: float | None = Field(
        None,
        ge=0,
        description=f"no command this long after a command [s]; default per decoder: {_per_decoder('dead_time_s')}",
    )
    single_stimulus_threshold_z: float | None = Field(
        None,
        gt=0,
        description="z-score a lone stimulus on offer (stop while the robot acts) needs to vote; default: "
        "the rule's --threshold-z, so stop is as easy to give alone; 8 rejects more rest windows but "
        "misses lone stops (docs/bci.md)",
    )
    sample_rate_hz: float = Field(_DEFAULTS.sample_rate_hz, gt=0, description="expected EEG sampling rate [Hz]")

    @field_validator("decoder")
    @classmethod
    def _known_decoder(cls, value: str) -> str:
        if value not in ONLINE_DECODERS:
            raise ValueError(f"unknown online decoder {value!r}; choose one of {list(ONLINE_DECODERS)}")
        return value

    @model_validator(mode="after")
    def _model_readable(self) -> SsvepConfig:
        if self.decoder in CALIBRATED_DECODERS:
            if not self.model:
                raise ValueError(f"decoder {self.decoder!r} needs --model PATH (from `surrogate ssvep calibrate`)")
            try:
                model, _ = load_model(
                    self.model, _DEFAULTS.frequencies_hz, self.sample_rate_hz, _DEFAULTS.channel_names
                )
            except ModelFileError as exc:
                raise ValueError(str(exc)) from exc
            if model_method(model) != calibration_method(self.decoder):
                raise ValueError(
                    f"{self.model!r} holds a {model_method(model)} model; --decoder {self.decoder} needs one from "
                    f"`surrogate ssvep calibrate --method {calibration_method(self.decoder)}`"
                )
        return self

    def decision(self) -> DecisionConfig:
        base = DEFAULT_RULES[self.decoder]
        return DecisionConfig(
            base.threshold_z if self.threshold_z is None else self.threshold_z,
            base.margin_z if self.margin_z is None else self.margin_z,
            base.agreeing_windows if self.agreeing_windows is None else self.agreeing_windows,
            base.dead_time_s if self.dead_time_s is None else self.dead_time_s,
        )

    def online(self) -> OnlineDecoderConfig:
        return OnlineDecoderConfig(
            sample_rate_hz=self.sample_rate_hz,
            decoder=self.decoder,
            window_s=self.window_s,
            hop_s=self.hop_s,
            n_harmonics=self.n_harmonics,
            rest_calibration_s=self.rest_calibration_s,
            rest_refit_s=DEFAULT_REST_REFIT_S[self.decoder] if self.rest_refit_s is None else self.rest_refit_s,
            rest_history_s=max(self.rest_history_s, self.rest_calibration_s),
            decision=self.decision(),
            single_stimulus_threshold_z=self.single_stimulus_threshold_z,
            model_path=self.model,
        )


class SsvepService:
    """Bus glue around :class:`OnlineDecoder` (thread-safe: stimuli arrive on another thread)."""

    def __init__(self, bus: Bus, cfg: SsvepConfig) -> None:
        self.cfg = cfg
        self.decoder = OnlineDecoder(cfg.online())
        self._lock = threading.Lock()
        self._stimuli: dict[str, Stimulus] = {}
        self._scores = bus.publisher("bci/scores")
        self._intents = bus.publisher("bci/intent")
        self.eeg = bus.subscribe("bci/eeg")
        self._stimuli_sub = bus.subscribe("ui/stimuli", callback=self._on_stimuli)
        self.problems = 0
        self._was_calibrated = False

    def _on_stimuli(self, item: Received[Message]) -> None:
        msg = item.message
        assert isinstance(msg, StimulusSet)
        with self._lock:
            if msg.set_id != self.decoder.set_id:
                log.info("stimulus set %d: %s", msg.set_id, [(s.id, s.frequency_hz) for s in msg.stimuli])
            self._stimuli = {s.id: s for s in msg.stimuli}
            for problem in self.decoder.set_stimuli(msg.set_id, timings_from_set(msg)):
                self._problem(problem)

    def _problem(self, text: str) -> None:
        self.problems += 1
        log.warning("%s", text)

    def handle(self, msg: EegChunk) -> None:
        chunk = Chunk(
            data=np.asarray(msg.data, dtype=float),
            channel_names=msg.channel_names,
            sample_rate_hz=msg.sample_rate_hz,
            first_sample=msg.first_sample,
            seq=msg.header.seq,
            stamp_s=msg.header.stamp_ns * 1e-9,
        )
        with self._lock:
            result = self.decoder.push(chunk)
            stimuli = dict(self._stimuli)
            if self.decoder.calibrated and not self._was_calibrated:
                self._was_calibrated = True
                log.info("rest calibration done: per-class normalisation fitted; intents enabled")
        for problem in result.problems:
            self._problem(problem)
        for window in result.windows:
            self._publish(window, stimuli)

    def _publish(self, window: WindowResult, stimuli: dict[str, Stimulus]) -> None:
        stamp_ns = round(window.end_time_s * 1e9)
        self._scores.publish(
            SsvepScores(
                header=self._scores.header(stamp_ns),
                set_id=window.set_id,
                decoder=self.cfg.decoder,
                window_s=self.decoder.cfg.window_s,
                stimulus_ids=list(window.stimulus_ids),
                frequencies_hz=list(window.frequencies_hz),
                scores=[float(s) for s in window.scores],
                normalized=[] if window.normalized is None else [float(z) for z in window.normalized],
            )
        )
        if window.selected is None or window.normalized is None:
            return
        stimulus = stimuli.get(window.stimulus_ids[window.selected])
        if stimulus is None:
            return
        confidence = max(0.0, float(window.normalized[window.selected]))
        log.info(
            "intent: %s (%s %s) at %.2f Hz, z %.1f",
            stimulus.id,
            stimulus.kind,
            stimulus.target,
            stimulus.frequency_hz,
            confidence,
        )
        self._intents.publish(
            Intent(
                header=self._intents.header(stamp_ns),
                set_id=window.set_id,
                stimulus_id=stimulus.id,
                frequency_hz=stimulus.frequency_hz,
                kind=stimulus.kind,
                target=stimulus.target,
                confidence=confidence,
                decoder=self.cfg.decoder,
            )
        )

    def close(self) -> None:
        self.eeg.close()
        self._stimuli_sub.close()


def run(bus: Bus, cfg: SsvepConfig, stop: threading.Event) -> None:
    service = SsvepService(bus, cfg)
    log.info(
        "decoder %s, window %.2f s, hop %.2f s, rule %s; calibrating on the first %.0f s of rest",
        cfg.decoder,
        service.decoder.cfg.window_s,
        cfg.hop_s,
        service.decoder.cfg.decision,
        cfg.rest_calibration_s,
    )
    try:
        for _ in ticks(bus, LOOP_PERIOD_S, stop, participant="ssvep"):
            for item in service.eeg.drain():
                assert isinstance(item.message, EegChunk)
                try:
                    service.handle(item.message)
                except Exception:  # a decoder bug must not take the BCI down; say what failed
                    log.exception("failed to decode chunk %d", item.message.header.seq)
    finally:
        service.close()


def main(argv: list[str] | None = None) -> int:
    import sys

    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "calibrate":
        from services.ssvep.calibrate_command import calibrate_main

        return calibrate_main(argv[1:])
    return service_main("ssvep", SsvepConfig, run, argv, description=__doc__)


if __name__ == "__main__":
    import sys

    sys.exit(main())
