"""The forearm template: a point cloud in the forearm's own frame, saved as a versioned ``.npz``.

The forearm frame is the scene's ``user_forearm`` site (:mod:`sim.people`): origin on the top
surface of the forearm, midway between elbow and wrist; at rest x points along the forearm
towards the hand (the user's forward), y to the user's left, z up. A pose of the forearm is
therefore ``T_camera_forearm``: it maps template points to the camera's optical frame.

File layout (``numpy.savez_compressed``): ``format`` (the string ``surrogate.forearm_template``),
``version`` (int, :data:`TEMPLATE_VERSION`), ``points_m`` (N, 3) float64 [m], ``normals``
(N, 3) unit vectors, both in the forearm frame, and ``metadata`` (a JSON string: how it was
recorded). A file of another format or version is refused with a message that says which.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

TEMPLATE_FORMAT = "surrogate.forearm_template"
TEMPLATE_VERSION = 1


class TemplateError(ValueError):
    """A forearm template file or array that cannot be used."""


@dataclass(frozen=True)
class ForearmTemplate:
    """``points_m`` (N, 3) [m] and outward ``normals`` (N, 3), both in the forearm frame;
    ``metadata``: JSON-ready facts about the recording (viewpoints, region, voxel size)."""

    points_m: np.ndarray
    normals: np.ndarray
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        points, normals = np.asarray(self.points_m), np.asarray(self.normals)
        if points.ndim != 2 or points.shape[1] != 3 or len(points) < 10:
            raise TemplateError(f"template points must have shape (N >= 10, 3), got {points.shape}")
        if normals.shape != points.shape:
            raise TemplateError(f"template normals must match the points' shape {points.shape}, got {normals.shape}")
        if not (np.all(np.isfinite(points)) and np.all(np.isfinite(normals))):
            raise TemplateError("template points and normals must be finite")

    def save(self, path: Path | str) -> Path:
        """Write the template to ``path`` (``.npz``); returns the path written."""
        out = Path(path)
        out.parent.mkdir(parents=True, exist_ok=True)
        with out.open("wb") as handle:
            np.savez_compressed(
                handle,
                format=np.array(TEMPLATE_FORMAT),
                version=np.array(TEMPLATE_VERSION),
                points_m=np.asarray(self.points_m, np.float64),
                normals=np.asarray(self.normals, np.float64),
                metadata=np.array(json.dumps(self.metadata, sort_keys=True)),
            )
        return out


def load_template(path: Path | str) -> ForearmTemplate:
    """Read a template written by :meth:`ForearmTemplate.save`; :class:`TemplateError` if the file
    is not a forearm template or has another version."""
    source = Path(path)
    if not source.is_file():
        raise TemplateError(f"no forearm template at {source} (record one: python -m services.vision.forearm.record)")
    try:
        with np.load(source, allow_pickle=False) as archive:
            contents = {name: archive[name] for name in archive.files}
    except (OSError, ValueError) as error:
        raise TemplateError(f"{source} is not a readable .npz forearm template: {error}") from error
    kind = str(contents.get("format", "")) if "format" in contents else None
    if kind != TEMPLATE_FORMAT:
        raise TemplateError(f"{source} is not a forearm template: format {kind!r}, expected {TEMPLATE_FORMAT!r}")
    version = int(contents["version"]) if "version" in contents else None
    if version != TEMPLATE_VERSION:
        raise TemplateError(
            f"{source} is forearm template version {version}, this code reads version {TEMPLATE_VERSION}: "
            "record the template again"
        )
    missing = [name for name in ("points_m", "normals", "metadata") if name not in contents]
    if missing:
        raise TemplateError(f"{source} lacks {missing} (a version-{TEMPLATE_VERSION} template has them)")
    return ForearmTemplate(contents["points_m"], contents["normals"], json.loads(str(contents["metadata"])))
