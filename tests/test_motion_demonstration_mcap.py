"""Demonstrations written as MCAP in the project's schemas read back with the official reader."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from mcap.reader import make_reader

from services.motion.demonstrations.demonstration import Demonstration, DemonstrationError
from services.motion.demonstrations.generator import generate_demonstrations
from services.motion.demonstrations.mcap_store import DemonstrationFileError, read_demonstrations, write_demonstrations


def test_write_then_read_back_every_trial(tmp_path: Path) -> None:
    demos = generate_demonstrations(2, seed=3)
    path = write_demonstrations(tmp_path / "demos.mcap", demos)
    with path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        schemas = {s.name for s in summary.schemas.values()}
        assert schemas == {"surrogate.DemonstrationTrial", "surrogate.HumanPose", "surrogate.GazeFixation"}
        counts = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
        validators: dict[int, jsonschema.Draft202012Validator] = {}
        for schema, _channel, message in reader.iter_messages():  # every message against its embedded schema
            if schema.id not in validators:
                validators[schema.id] = jsonschema.Draft202012Validator(json.loads(schema.data))
            validators[schema.id].validate(json.loads(message.data))
    assert counts["surrogate/motion/demo/trial"] == len(demos)
    assert counts["surrogate/motion/demo/pose"] == sum(len(d.wrist_m) for d in demos)
    assert counts["surrogate/motion/demo/fixation"] == sum(len(d.fixations) for d in demos)
    back = read_demonstrations(path)
    assert [d.trial_id for d in back] == [d.trial_id for d in demos]
    for a, b in zip(demos, back, strict=True):
        assert a.action == b.action and a.source == b.source
        np.testing.assert_allclose(b.wrist_m, a.wrist_m, atol=1e-12)
        np.testing.assert_allclose(b.head_xyzw, a.head_xyzw, atol=1e-12)
        assert [f.target for f in b.fixations] == [f.target for f in a.fixations]
        np.testing.assert_allclose([f.start_s for f in b.fixations], [f.start_s for f in a.fixations], atol=1e-9)


def test_a_file_without_demonstrations_is_named(tmp_path: Path) -> None:
    path = write_demonstrations(tmp_path / "empty.mcap", [])
    with pytest.raises(DemonstrationFileError, match="holds no motion/demo/trial messages"):
        read_demonstrations(path)


def test_inconsistent_demonstrations_are_refused() -> None:
    d = generate_demonstrations(1, seed=0)[0]
    with pytest.raises(DemonstrationError, match=r"head_xyzw must be finite with shape"):
        Demonstration(d.action, d.sample_rate_hz, d.wrist_m, d.head_xyzw[:-1], d.torso_xyzw, d.fixations)
    give = generate_demonstrations(1, seed=0)[3]
    with pytest.raises(DemonstrationError, match="fixates"):
        Demonstration(d.action, d.sample_rate_hz, d.wrist_m, d.head_xyzw, d.torso_xyzw, give.fixations[:2])
