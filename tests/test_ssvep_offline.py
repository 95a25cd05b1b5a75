"""The offline figures of issue 4 on synthetic subjects the decoders never saw (seeds 1000+,
typical preset), with the evaluation's own code and configuration; and the experiment's CLI."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO, surrogate_command

from services.experiments.bci_offline import DECODERS, FIRST_EVALUATION_SEED, OfflineConfig, evaluate_subject

CFG = OfflineConfig(windows_s=(1.0, 2.0))


@pytest.fixture(scope="module")
def typical_results() -> list[dict[str, dict[str, int]]]:
    return [evaluate_subject(CFG.first_seed + i, "typical", CFG) for i in range(CFG.n_subjects)]


def accuracy(results: list[dict[str, dict[str, int]]], decoder: str, window: str) -> float:
    return float(np.mean([r[decoder][window] / r["n_trials"][window] for r in results]))


def test_evaluation_subjects_are_not_development_subjects() -> None:
    assert CFG.first_seed == FIRST_EVALUATION_SEED >= 1000  # tuning used seeds below 100


def test_fbcca_reaches_90_percent_at_2_s_without_labelled_calibration(typical_results: list) -> None:  # type: ignore[type-arg]
    assert accuracy(typical_results, "fbcca", "2.0") >= 0.90


def test_ensemble_trca_reaches_88_percent_at_1_s_with_6_calibration_trials(typical_results: list) -> None:  # type: ignore[type-arg]
    assert CFG.calibration_trials <= 6
    assert accuracy(typical_results, "etrca", "1.0") >= 0.88


def test_tdca_beats_ensemble_trca_at_1_s_with_the_same_calibration(typical_results: list) -> None:  # type: ignore[type-arg]
    assert accuracy(typical_results, "tdca", "1.0") >= 0.88
    assert accuracy(typical_results, "tdca", "1.0") > accuracy(typical_results, "etrca_folded", "1.0")


def test_filter_bank_and_calibration_help(typical_results: list) -> None:  # type: ignore[type-arg]
    assert accuracy(typical_results, "fbcca", "2.0") > accuracy(typical_results, "cca", "2.0")
    assert accuracy(typical_results, "etrca", "1.0") > accuracy(typical_results, "fbcca", "1.0")


def test_experiment_cli_writes_json_table_and_plots(tmp_path: Path) -> None:
    out = tmp_path / "bci"
    json_path = tmp_path / "figures.json"
    proc = subprocess.run(
        surrogate_command(
            "experiment", "bci", "--quick", "--no-online", "--jobs", "1", "--out", str(out), "--json", str(json_path)
        ),
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert "accuracy % / ITR bits/min" in proc.stdout
    report = json.loads(json_path.read_text())
    assert set(report["offline"]) == set(DECODERS)
    for decoder in DECODERS:
        assert set(report["offline"][decoder]) == {"weak", "typical", "good"}
        for preset_cells in report["offline"][decoder].values():
            assert set(preset_cells) == {"1.0", "2.0"}
            for cell in preset_cells.values():
                assert 0.0 <= cell["accuracy"] <= 1.0 and cell["itr_bits_per_min"] >= 0.0
    assert report["online"]["available"] is False
    assert (out / "bci_accuracy.png").stat().st_size > 10_000 and (out / "bci_itr.png").stat().st_size > 10_000
