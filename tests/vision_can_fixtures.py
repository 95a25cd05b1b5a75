"""Shared fixtures of the can tests: one learned model per session, one evaluation rig per module.

Import them (``from vision_can_fixtures import fixture_can_detector, ...``); tests ask for them
by their names ``can_model``, ``can_detector``, ``rig``.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from collections.abc import Iterator
from pathlib import Path

import pytest

from services.vision.textured.detector import CanDetector
from services.vision.textured.eval_scene import EvaluationRig
from services.vision.textured.model import CanFeatureModel, build_can_model, load_can_model

MODEL_VIEWS = 240
"""As many views as the benchmark's model: fewer lose recall on the label's plainer sides."""


@pytest.fixture(scope="session", name="can_model")
def fixture_can_model(tmp_path_factory: pytest.TempPathFactory) -> CanFeatureModel:
    path: Path = tmp_path_factory.mktemp("can_model") / "can.npz"
    build_can_model(n_views=MODEL_VIEWS, seed=0).save(path)
    return load_can_model(path)


@pytest.fixture(scope="session", name="can_detector")
def fixture_can_detector(can_model: CanFeatureModel) -> CanDetector:
    return CanDetector().fit(can_model)


@pytest.fixture(scope="module", name="rig")
def fixture_rig() -> Iterator[EvaluationRig]:
    r = EvaluationRig(distractors=True)
    yield r
    r.close()
