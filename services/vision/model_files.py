"""The files the learned detectors need, built once on first use when they are missing.

- the can's feature model (:mod:`services.vision.textured.model`: 240 rendered views, seed 0,
  ~15 s on one core), default ``out/can_model.npz``;
- the forearm template (:mod:`services.vision.forearm.template_recording`, ~2 s), default
  ``out/forearm_template.npz``.

Both are deterministic (the same code gives the same file), git-ignored and not committed. A
file is written under a temporary name and renamed, so two processes building it at once never
read half a file. A file that exists but is of another format version is not rebuilt: its loader
refuses it with a message naming the command that rebuilds it.
"""

from __future__ import annotations

import logging
import os
import time
from pathlib import Path

from services.vision.forearm.template import ForearmTemplate, load_template
from services.vision.textured.model import CanFeatureModel, load_can_model

log = logging.getLogger("surrogate.vision")
REPO = Path(__file__).resolve().parents[2]
DEFAULT_CAN_MODEL = REPO / "out" / "can_model.npz"
DEFAULT_FOREARM_TEMPLATE = REPO / "out" / "forearm_template.npz"


def _temporary(path: Path) -> Path:
    return path.with_name(f".{path.stem}.{os.getpid()}.{time.monotonic_ns()}{path.suffix}")


def can_model(path: Path | str | None = None) -> CanFeatureModel:
    """The can model at ``path`` (default :data:`DEFAULT_CAN_MODEL`), built there if missing."""
    target = Path(path) if path else DEFAULT_CAN_MODEL
    if not target.exists():
        from services.vision.textured.model import build_can_model

        log.info("no can model at %s: building it (240 rendered views, ~15 s)", target)
        os.environ.setdefault("MUJOCO_GL", "egl")
        temporary = build_can_model(n_views=240, seed=0).save(_temporary(target))
        temporary.replace(target)
    return load_can_model(target)


def forearm_template(path: Path | str | None = None) -> ForearmTemplate:
    """The forearm template at ``path`` (default :data:`DEFAULT_FOREARM_TEMPLATE`), recorded there if missing."""
    target = Path(path) if path else DEFAULT_FOREARM_TEMPLATE
    if not target.exists():
        from services.vision.forearm.template_recording import record_template
        from services.vision.forearm.views import ForearmScene

        log.info("no forearm template at %s: recording it (~2 s)", target)
        os.environ.setdefault("MUJOCO_GL", "egl")
        scene = ForearmScene()
        try:
            template = record_template(scene)
        finally:
            scene.close()
        target.parent.mkdir(parents=True, exist_ok=True)
        template.save(_temporary(target)).replace(target)
    return load_template(target)
