"""The can detector against the simulator's ground truth, without the bus.

Three sets of seeded head-camera views of the room with the distractor cans on the desk:

- *can views*: the can 0.5-1.2 m from the camera, wholly in the image, turned at random; a
  detection within :data:`MATCH_RADIUS_M` of the can counts, one farther away is false;
- *distractor views*: the same kind of views with the can hidden (under the floor): the two
  look-alikes are in view, any detection is false;
- *empty views*: random places and head directions in the room with every can hidden.

:func:`evaluate` returns the figures the checks read (``can.{median_mm,p95_mm,recall}``,
``false_detections``) and one record per view. Noise-free renders (the camera noise model is
not applied here).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.vision.textured.detector import CanDetector
from services.vision.textured.eval_scene import (
    EvaluationRig,
    seeded_can_views,
    seeded_empty_views,
    set_head,
    stage_can_view,
)
from services.vision.textured.outline import can_outline_pixels
from sim import layout as L
from sim.distractors import DISTRACTOR_BODIES
from sim.world import CAN_BODY

MATCH_RADIUS_M = 0.05
"""A detection this close to the can's centre [m] is the can; any other detection is false."""


@dataclass(frozen=True)
class ViewRecord:
    """One evaluated view: its ``kind`` (``can``, ``distractors``, ``empty``), the true
    ``distance_m`` of the can (NaN if hidden), the position ``error_mm`` (NaN if not detected),
    whether a detection was ``false``, and the detector's ``reason`` for reporting nothing."""

    kind: str
    distance_m: float
    error_mm: float
    false: bool
    reason: str | None


def _wholly_in_view(rig: EvaluationRig, margin_px: float = 2.0) -> bool:
    truth = rig.truth(CAN_BODY)
    k = rig.intrinsics
    if truth.position[2] < 0.1:
        return False
    uv = can_outline_pixels(truth.rotation, truth.position, k.matrix(), L.CAN_RADIUS, L.CAN_HEIGHT)
    return bool(
        uv[:, 0].min() >= margin_px
        and uv[:, 1].min() >= margin_px
        and uv[:, 0].max() <= k.width - 1 - margin_px
        and uv[:, 1].max() <= k.height - 1 - margin_px
    )


def evaluate(
    detector: CanDetector,
    n_can_views: int,
    n_distractor_views: int,
    n_empty_views: int,
    seed: int = 0,
    rig: EvaluationRig | None = None,
    progress: bool = False,
    distance_m: tuple[float, float] = (0.5, 1.2),
) -> tuple[dict[str, object], list[ViewRecord]]:
    """Run ``detector`` on the three view sets (seeded by ``seed``; the can views at a true
    camera-to-can distance within ``distance_m`` [m]); ``(figures, records)``."""
    own_rig = rig is None
    rig = rig or EvaluationRig(distractors=True)
    records: list[ViewRecord] = []
    try:
        candidates = iter(
            seeded_can_views(20 * n_can_views + 20, seed, distance_m=(distance_m[0] - 0.05, distance_m[1]))
        )
        while sum(r.kind == "can" for r in records) < n_can_views:
            view = next(candidates)
            stage_can_view(rig, view)
            if not distance_m[0] <= rig.truth(CAN_BODY).distance_m <= distance_m[1] or not _wholly_in_view(rig):
                continue
            records.append(_run(detector, rig, "can"))
            if progress:
                print(f"  can view {sum(r.kind == 'can' for r in records)}/{n_can_views}", end="\r", flush=True)
        for view in seeded_can_views(n_distractor_views, seed + 1):
            stage_can_view(rig, view)
            rig.place_can(CAN_BODY, None, 0.0)
            records.append(_run(detector, rig, "distractors"))
        empty = iter(seeded_empty_views(20 * n_empty_views + 20, seed + 2))
        while sum(r.kind == "empty" for r in records) < n_empty_views:
            stance, (pitch, yaw) = next(empty)
            rig.reset()
            rig.place_robot(stance.x, stance.y, stance.yaw)
            for name in (CAN_BODY, *DISTRACTOR_BODIES):
                rig.place_can(name, None, 0.0)
            set_head(rig, pitch, yaw)
            records.append(_run(detector, rig, "empty"))
    finally:
        if own_rig:
            rig.close()
    if progress:
        print()
    return summarise(records), records


def _run(detector: CanDetector, rig: EvaluationRig, kind: str) -> ViewRecord:
    rgb, depth = rig.render()
    result = detector.detect(rgb, depth, rig.intrinsics)
    truth = rig.truth(CAN_BODY)
    hidden = kind != "can"
    distance = float("nan") if hidden else truth.distance_m
    if not result.detections:
        return ViewRecord(kind, distance, float("nan"), False, result.reason)
    error = float(np.linalg.norm(result.detections[0].position_m - truth.position))
    if hidden or error > MATCH_RADIUS_M:
        return ViewRecord(kind, distance, float("nan"), True, None)
    return ViewRecord(kind, distance, 1000.0 * error, False, None)


def summarise(records: list[ViewRecord]) -> dict[str, object]:
    """The figures: ``can.{median_mm, p95_mm, recall, n_views}``, ``false_detections`` (over all
    views), and the count of each set."""
    can = [r for r in records if r.kind == "can"]
    errors = np.array([r.error_mm for r in can if np.isfinite(r.error_mm)])
    return {
        "can": {
            "median_mm": float(np.median(errors)) if errors.size else float("nan"),
            "p95_mm": float(np.percentile(errors, 95)) if errors.size else float("nan"),
            "recall": float(errors.size / len(can)) if can else float("nan"),
            "n_views": len(can),
        },
        "false_detections": int(sum(r.false for r in records)),
        "n_distractor_views": sum(r.kind == "distractors" for r in records),
        "n_empty_views": sum(r.kind == "empty" for r in records),
    }
