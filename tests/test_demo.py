"""``surrogate demo``: the README's main job runs headless, records, and reads its recording back."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest
from conftest import free_port, surrogate_command
from mcap.reader import make_reader

from schemas.registry import topic_for_key

pytestmark = pytest.mark.slow


def test_demo_records_and_summarises(tmp_path: Path) -> None:
    out = tmp_path / "demo.mcap"
    summary_path = tmp_path / "summary.json"
    result = subprocess.run(
        surrogate_command(
            "demo",
            "--duration",
            "1",  # the recorder records the whole start-up, so 1 s after it is enough for every check
            "--out",
            str(out),
            "--json",
            str(summary_path),
            "--connect",
            f"tcp/127.0.0.1:{free_port()}",
        ),
        cwd=tmp_path,  # not the repository: the stack must find its files by itself
        capture_output=True,
        text=True,
        timeout=240,
        env={**os.environ, "MUJOCO_GL": "egl", "SURROGATE_LOG": "INFO"},
    )
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert f"Recording: {out}" in result.stdout and "Open it in Foxglove" in result.stdout
    summary = json.loads(summary_path.read_text())
    topics = {c["topic"]: c for c in summary["channels"]}
    assert "surrogate/sim/clock" in topics, "neither the simulator nor the clock source ran"
    # 100 Hz of sim time; the simulator may run well below real time on a shared 2-core machine
    assert topics["surrogate/sim/clock"]["messages"] >= 10
    assert any(t.startswith("surrogate/diag/") for t in topics)

    with open(out, "rb") as stream:
        reader = make_reader(stream)
        mcap_summary = reader.get_summary()
        assert mcap_summary is not None
        for channel in mcap_summary.channels.values():
            schema = mcap_summary.schemas[channel.schema_id]
            assert schema.encoding == "jsonschema" and channel.message_encoding == "json"
            if not channel.topic.endswith("/_invalid"):
                assert schema.name == topic_for_key(channel.topic).model.schema_name
        assert sum(mcap_summary.statistics.channel_message_counts.values()) == summary["messages"]  # type: ignore[union-attr]
