"""``surrogate eeg``: synthetic 8-channel EEG of a simulated user, streamed on sim time.

Subscribes ``ui/stimuli`` (what flickers, with its phase) and ``user/attention`` (what the
simulated user looks at) and publishes ``bci/eeg`` chunks whose samples follow sim time: sample
``i`` is at ``t0 + i / fs`` where ``t0`` is the first sim-clock reading. The synthesizer sits behind
:class:`services.eeg.source.EegSource`, and so does an amplifier: ``--source lsl --stream NAME``
reads a Lab Streaming Layer stream instead (:mod:`services.eeg.lsl_service`).
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from schemas.base import Message
from schemas.bci import Attention, EegChunk, StimulusSet
from services.bus_api import Bus
from services.clock import SimClock
from services.eeg.montage import CHANNEL_NAMES
from services.eeg.presets import PRESETS
from services.eeg.stimuli import timings_from_set
from services.eeg.subject import SubjectModel
from services.eeg.synthesizer import EegSynthesizer
from services.runtime import service_main
from services.subscription import Received
from services.ticks import ticks

log = logging.getLogger("surrogate.eeg")
EEG_SOURCES = ("synth", "lsl")


class EegConfig(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    source: str = Field(
        "synth", description="synth: the synthetic subject; lsl: an amplifier's Lab Streaming Layer stream (--stream)"
    )
    stream: str = Field("", description="--source lsl: name of the LSL stream to read")
    lsl_resolve_timeout_s: float = Field(10.0, gt=0, description="--source lsl: how long to look for the stream [s]")
    subject_seed: int = Field(0, description="seed of the synthetic subject (traits)")
    session_seed: int = Field(0, description="seed of this session's noise")
    preset: str = Field("typical", description=f"SNR preset: one of {sorted(PRESETS)}")
    sample_rate_hz: float = Field(256.0, gt=0, description="sampling rate [Hz]")
    chunk_samples: int = Field(32, ge=1, description="samples per published chunk")
    artefacts: bool = Field(True, description="blinks and EMG bursts")
    line_noise: bool = Field(True, description="50 Hz mains pick-up")
    alpha: bool = Field(True, description="alpha rhythm")
    loop_period_s: float = Field(
        0.01, gt=0, le=0.125, description="how often the loop checks for due chunks [s of sim time]"
    )

    @field_validator("preset")
    @classmethod
    def _known_preset(cls, value: str) -> str:
        if value not in PRESETS:
            raise ValueError(f"unknown SNR preset {value!r}; choose one of {sorted(PRESETS)}")
        return value

    @field_validator("source")
    @classmethod
    def _known_source(cls, value: str) -> str:
        if value not in EEG_SOURCES:
            raise ValueError(f"unknown EEG source {value!r}; choose one of {list(EEG_SOURCES)}")
        return value

    @model_validator(mode="after")
    def _stream_named(self) -> EegConfig:
        if self.source == "lsl" and not self.stream:
            raise ValueError("--source lsl needs --stream NAME (the LSL stream's name)")
        return self


class EegService:
    """The loop of ``surrogate eeg``; separate from :func:`run` so tests can drive it."""

    def __init__(self, bus: Bus, cfg: EegConfig, clock: SimClock) -> None:
        self.cfg = cfg
        self.clock = clock
        subject = SubjectModel.sample(cfg.subject_seed, cfg.preset)
        self._lock = threading.Lock()
        self._start_ns: int | None = None
        self._synth: EegSynthesizer | None = None
        self.subject = subject
        self._pending: list[Callable[[EegSynthesizer], None]] = []
        self._last_attended: str | None = None
        self._set_id: int | None = None
        self._pub = bus.publisher("bci/eeg")
        self._subs = [
            bus.subscribe("ui/stimuli", callback=self._on_stimuli),
            bus.subscribe("user/attention", callback=self._on_attention),
        ]

    def _schedule(self, action: Callable[[EegSynthesizer], None]) -> None:
        """Apply ``action`` to the synthesizer now, or once it exists (at the first clock reading)."""
        with self._lock:
            if self._synth is None:
                self._pending.append(action)
            else:
                action(self._synth)

    def _on_stimuli(self, item: Received[Message]) -> None:
        msg = item.message
        assert isinstance(msg, StimulusSet)
        if msg.set_id == self._set_id:
            return  # the periodic re-send of the set on display
        self._set_id = msg.set_id
        log.info("stimulus set %d: %s", msg.set_id, [(s.id, s.frequency_hz) for s in msg.stimuli])
        timings, at_s = timings_from_set(msg), msg.header.stamp_ns * 1e-9
        self._schedule(lambda synth: synth.show_stimuli(timings, at_s))

    def _on_attention(self, item: Received[Message]) -> None:
        msg = item.message
        assert isinstance(msg, Attention)
        if msg.stimulus_id == self._last_attended:
            return
        self._last_attended = msg.stimulus_id
        stimulus_id, at_s = msg.stimulus_id or None, msg.header.stamp_ns * 1e-9
        self._schedule(lambda synth: synth.attend(stimulus_id, at_s))

    def step(self, now_ns: int | None = None) -> int:
        """Publish every chunk whose last sample is due by ``now_ns`` (default: the clock's time);
        returns how many."""
        if now_ns is None:
            if not self.clock.started:
                return 0
            now_ns = self.clock.now_ns()
        with self._lock:
            if self._synth is None:
                self._start_ns = now_ns
                cfg = self.cfg
                self._synth = EegSynthesizer(
                    self.subject,
                    cfg.session_seed,
                    cfg.sample_rate_hz,
                    now_ns * 1e-9,
                    cfg.artefacts,
                    cfg.line_noise,
                    cfg.alpha,
                )
                for action in self._pending:
                    action(self._synth)
                self._pending.clear()
            synth = self._synth
        assert self._start_ns is not None
        fs = synth.sample_rate_hz
        due = int((now_ns - self._start_ns) * fs // 1_000_000_000)
        published = 0
        while synth.next_sample + self.cfg.chunk_samples <= due:
            first = synth.next_sample
            with self._lock:
                data = synth.read(self.cfg.chunk_samples)
            stamp_ns = self._start_ns + round(first * 1e9 / fs)
            self._pub.publish(
                EegChunk(
                    header=self._pub.header(stamp_ns, frame_id="eeg_cap"),
                    sample_rate_hz=fs,
                    channel_names=list(synth.channel_names),
                    first_sample=first,
                    data=np.round(data, 3).tolist(),
                )
            )
            published += 1
        return published

    def close(self) -> None:
        for sub in self._subs:
            sub.close()


def run(bus: Bus, cfg: EegConfig, stop: threading.Event) -> None:
    if cfg.source == "lsl":
        from services.eeg.lsl_service import run_lsl

        run_lsl(
            bus,
            cfg.stream,
            CHANNEL_NAMES,
            cfg.sample_rate_hz,
            cfg.chunk_samples,
            cfg.loop_period_s,
            cfg.lsl_resolve_timeout_s,
            stop,
        )
        return
    service = EegService(bus, cfg, bus.sim_clock())
    log.info(
        "subject %d (%s preset, %.1f dB), session %d",
        cfg.subject_seed,
        cfg.preset,
        service.subject.snr_db,
        cfg.session_seed,
    )
    try:
        for tick in ticks(bus, cfg.loop_period_s, stop, participant="eeg"):
            service.step(tick.stamp_ns)
    finally:
        service.close()


def main(argv: list[str] | None = None) -> int:
    return service_main("eeg", EegConfig, run, argv, description=__doc__, role="user_standin")


if __name__ == "__main__":
    import sys

    sys.exit(main())
