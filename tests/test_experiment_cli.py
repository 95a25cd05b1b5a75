"""``surrogate experiment`` fails loudly: a misspelt flag is an error, and a part of the stack killed
mid-run ends the command with a non-zero status that names it (the report is still written)."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import time
from pathlib import Path

import pytest
from conftest import REPO, surrogate_command
from ssvep_sessions import short_scenario


def test_a_misspelt_flag_is_an_error() -> None:
    result = subprocess.run(
        surrogate_command("experiment", "bci", "--onlien-decoder", "fbcca"), cwd=REPO, capture_output=True, text=True
    )
    assert result.returncode == 2
    assert "unrecognized arguments: --onlien-decoder" in result.stderr


@pytest.mark.slow
def test_a_service_killed_mid_run_fails_the_experiment_and_is_named(tmp_path: Path) -> None:
    scenario = short_scenario(tmp_path / "long_rest.yaml", [], first_rest_s=600)
    sessions = tmp_path / "sessions"
    argv = surrogate_command(
        "experiment", "bci", "--online-only", "--no-plots", "--online-decoder", "fbcca", "--online-seed", "3",
        "--online-scenario", scenario, "--online-log-dir", str(sessions), "--out", str(tmp_path),
        "--online-rtf", "1",
    )  # fmt: skip
    proc = subprocess.Popen(argv, cwd=REPO, env=os.environ.copy(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    logs = sessions / "bci_online_seed3" / "logs.txt"
    try:
        deadline = time.monotonic() + 180
        pid = None
        while time.monotonic() < deadline and pid is None:
            text = logs.read_text() if logs.exists() else ""
            match = re.search(r"started ssvep \(pid (\d+)\)", text)
            if match and "started clock" in text:
                pid = int(match.group(1))
            time.sleep(0.2)
        assert pid is not None, "the session did not start"
        time.sleep(2.0)  # mid-run
        os.kill(pid, signal.SIGKILL)
        out, _ = proc.communicate(timeout=180)
    finally:
        if proc.poll() is None:
            proc.kill()
    text = out.decode(errors="replace")
    assert proc.returncode == 1, text[-3000:]
    assert "the online part failed" in text and "service 'ssvep' was killed by signal 9" in text, text[-3000:]
    report = json.loads((tmp_path / "bci.json").read_text())
    assert "ssvep" in report["online"]["failed"]
