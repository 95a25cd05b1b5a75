"""Shared pieces of the SSVEP tests: a short four-arrow scenario, a good user commanding through it
in the closed loop, and an idle stream fed to a decoder."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from services.eeg.stimuli import StimulusTiming
from services.eeg.subject import SubjectModel
from services.eeg.synthesizer import EegSynthesizer
from services.experiments.bci_closed_loop import ClosedLoopConfig, run_subject
from services.ssvep.calibration import CalibrationConfig
from services.ssvep.online import Chunk, OnlineDecoder, OnlineDecoderConfig

FS = 256.0

FOUR_ARROWS = """refresh_hz: 60
stimuli:
  - {id: forward, frequency_hz: 6.0, phase_rad: 0.0, kind: direction, target: forward, label: forward}
  - {id: left, frequency_hz: 8.0, phase_rad: 1.5708, kind: direction, target: left, label: left}
  - {id: right, frequency_hz: 9.0, phase_rad: 3.1416, kind: direction, target: right, label: right}
  - {id: stop, frequency_hz: 10.0, phase_rad: 4.7124, kind: stop, target: stop, label: stop}
"""


def short_scenario(path: Path, commands: list[str], first_rest_s: float = 35.0, last_rest_s: float = 10.0) -> str:
    """A scenario file at ``path``: ``first_rest_s`` of rest (the rest calibration), ``commands``
    (script lines such as ``"go: left"``), ``last_rest_s`` of rest; returns its path."""
    lines = ["script:", f"  - rest: {first_rest_s:g}", *(f"  - {c}" for c in commands), f"  - rest: {last_rest_s:g}"]
    path.write_text(FOUR_ARROWS + "\n".join(lines) + "\n")
    return str(path)


COMMANDS = ["go: forward", "go: left", "go: right", "select: stop", "go: left", "go: forward"]


def good_user_session(
    tmp_path: Path, decoder: OnlineDecoderConfig, calibration: CalibrationConfig | None = None
) -> dict[str, Any]:
    """Closed-loop figures of a good-preset user (subject 4) giving :data:`COMMANDS` with ``decoder``
    (calibrated first with ``calibration`` if it needs a model)."""
    cfg = replace(
        ClosedLoopConfig(),
        scenario=short_scenario(tmp_path / "short.yaml", COMMANDS),
        preset="good",
        decoder=decoder,
        calibration=calibration or CalibrationConfig(),
    )
    return run_subject(4, cfg)


@dataclass
class IdleStream:
    selections: list[float]
    """End times [s] of the windows that issued an intent."""
    decoded: int
    """Windows decoded after the rest calibration."""


def idle_stream(decoder: OnlineDecoder, seed: int, minutes: float) -> IdleStream:
    """Feed ``decoder`` a seeded typical user resting ``minutes`` after its rest calibration, four
    stimuli shown and none attended; every chunk must go through without a problem."""
    stimuli = tuple(StimulusTiming(f"s{k}", f, 0.013 * k) for k, f in enumerate((6.0, 8.0, 9.0, 10.0)))
    subject = SubjectModel.sample(seed, "typical")
    synth = EegSynthesizer(subject, session_seed=seed)
    synth.show_stimuli(stimuli, 0.0)
    decoder.set_stimuli(1, stimuli)
    out, seq = IdleStream([], 0), 0
    while synth.next_sample / FS < decoder.cfg.rest_calibration_s + 2.0 + 60.0 * minutes:
        first = synth.next_sample
        result = decoder.push(Chunk(synth.read(64), subject.channel_names, FS, first, seq, first / FS))
        seq += 1
        assert result.problems == []
        out.decoded += sum(w.normalized is not None for w in result.windows)
        out.selections += [w.end_time_s for w in result.windows if w.selected is not None]
    return out
