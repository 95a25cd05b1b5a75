"""The online BCI evaluation end to end: real router, every service its own OS process."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

from services.experiments.bci_online import OnlineConfig, format_table, run_online

REPO = Path(__file__).resolve().parents[1]
SHORT_SESSION = """
stimuli:
  - {id: forward, frequency_hz: 6.0, phase_rad: 0.0, kind: direction, target: forward}
  - {id: left, frequency_hz: 8.0, phase_rad: 1.5708, kind: direction, target: left}
  - {id: right, frequency_hz: 9.0, phase_rad: 3.1416, kind: direction, target: right}
  - {id: stop, frequency_hz: 10.0, phase_rad: 4.7124, kind: stop, target: stop}
script:
  - rest: FIRST_REST_S
  - go: left
  - select: stop
  - rest: 4
  - go: forward
  - rest: 2
"""


def short_scenario(tmp_path: Path, first_rest_s: float = 3.0) -> str:
    path = tmp_path / "short.yaml"
    path.write_text(SHORT_SESSION.replace("FIRST_REST_S", str(first_rest_s)))
    return str(path)


@pytest.mark.slow
def test_session_with_an_oracle_decoder_measures_its_delay(tmp_path: Path) -> None:
    standin = str(REPO / "tests" / "bci_standin.py")
    cfg = OnlineConfig(
        scenario=short_scenario(tmp_path),
        rtf=0.0,  # lockstep as fast as it goes: the delay is on sim time, so it does not depend on the pace
        seed=3,
        log_dir=str(tmp_path / "logs"),
        warmup_s=0.0,
        eeg_command=("python", standin, "eeg"),
        ssvep_command=("python", standin, "ssvep", "--delay-s", "1.2"),
    )
    figures = run_online(cfg)
    assert figures["n_commands"] == 3
    assert figures["recognised_within_2_5s"] == 1.0
    assert figures["median_delay_s"] == pytest.approx(1.2, abs=0.05)
    assert figures["false_activations_per_min"] == 0.0 and figures["wrong_command_rate"] == 0.0
    assert [c["stimulus_id"] for c in figures["commands"]] == ["left", "stop", "forward"]
    # rest: the session minus each command's dwell (delay + reaction) and grace
    assert 0.05 < figures["rest_minutes"] < figures["session_minutes"]
    assert "recognised within 2.5 s" in format_table(figures)


@pytest.mark.slow
@pytest.mark.skipif(
    importlib.util.find_spec("services.eeg.main") is None or importlib.util.find_spec("services.ssvep.main") is None,
    reason="services/eeg/main.py or services/ssvep/main.py not built yet",
)
def test_session_with_the_real_synthesizer_and_decoder(tmp_path: Path) -> None:
    # a short calibration (10 s of rest) keeps the session under a minute; the figures of issue 4
    # come from the full session (compose/scenarios/bci_online.yaml), not from this test. Lockstep
    # as fast as it goes (rtf 0): every window is decoded whatever the pace, so the figures hold
    cfg = OnlineConfig(
        scenario=short_scenario(tmp_path, first_rest_s=12.0),
        rtf=0.0,
        seed=1,
        warmup_s=10.0,
        ssvep_args=("--rest-calibration-s", "10"),
        log_dir=str(tmp_path / "logs"),
    )
    figures = run_online(cfg)
    print(format_table(figures), file=sys.stderr)
    assert figures["n_commands"] == 3
    decoding_s = figures["session_minutes"] * 60 + cfg.warmup_s - 2.0  # first window after 2 s of EEG
    assert figures["scores_received"] >= 0.5 * 4.0 * decoding_s  # ~4 windows a second reached the bus
    assert figures["n_recognised"] >= 1
    assert figures["n_wrong"] <= 1
