"""The learned detectors' parts of ``surrogate experiment vision``: the textured can and the
forearm against the simulator's ground truth, on seeded views rendered through the camera's
noise model (on, seeded by ``--seed``), without the bus (the detectors the service runs, called
directly, frame by frame as the service's workers call them).

- ``can.{median_mm,p95_mm,recall}`` (:mod:`services.vision.textured.evaluation`): views of the
  can at ``--can-distance`` (default 0.6-1.2 m: the sensor reads no depth nearer than 0.5 m, so
  below ~0.55 m the can's near side has none, and the detector needs depth), the two look-alike
  cans beside it; views with only the look-alikes and views without any can; the false ones
  (another can or anything else taken for the can) are ``can.false_detections``;
- ``forearm.{median_mm,p95_mm}`` (:mod:`services.vision.forearm.evaluation`): single-view
  registrations on the box placed from the HMD marker, 0.6-1.5 m, ±45°; ``forearm_tracking``
  (ICP while the arm is raised); views without people, ``forearm.false_detections``.

Seeds below 100 are development seeds (the detectors' defaults were tuned on seed 1 with the
noise on); seeds from 1000 are held out (:data:`services.experiments.seeds.HELD_OUT_SEEDS_FROM`).
"""

from __future__ import annotations

import argparse
import time
from typing import Any


def add_arguments(p: Any) -> None:
    p.add_argument("--can-views", type=int, default=200, help="seeded views of the can (0: skip the can)")
    p.add_argument("--can-other-views", type=int, default=40, help="views with only the look-alikes; as many empty")
    p.add_argument("--can-distance", type=float, nargs=2, default=(0.6, 1.2), metavar=("NEAR", "FAR"))
    p.add_argument("--forearm-views", type=int, default=80, help="seeded forearm views (0: skip the forearm)")
    p.add_argument("--forearm-sequences", type=int, default=4, help="tracked arm-raise sequences")
    p.add_argument("--forearm-empty-views", type=int, default=20, help="views without people")


def can_part(args: argparse.Namespace) -> dict[str, Any]:
    """The can's figures (``available: false`` with the reason if skipped)."""
    if args.can_views <= 0:
        return {"available": False, "reason": "skipped (--can-views 0)"}
    import cv2

    from services.camera.noise_config import CameraNoiseConfig
    from services.vision.model_files import can_model
    from services.vision.textured.detector import CanDetector
    from services.vision.textured.eval_scene import EvaluationRig
    from services.vision.textured.evaluation import evaluate

    cv2.setNumThreads(1)
    started = time.monotonic()
    detector = CanDetector().fit(can_model())
    rig = EvaluationRig(distractors=True, noise=CameraNoiseConfig(seed=args.seed))
    figures, records = evaluate(
        detector,
        args.can_views,
        args.can_other_views,
        args.can_other_views,
        args.seed,
        rig,
        progress=True,
        distance_m=tuple(args.can_distance),
    )
    can = dict(figures["can"])  # type: ignore[call-overload]
    can.update(
        {
            "median_mm": round(can["median_mm"], 3),
            "p95_mm": round(can["p95_mm"], 3),
            "recall": round(can["recall"], 4),
            "distance_m": list(args.can_distance),
            "false_detections": figures["false_detections"],
            "lookalike_views": figures["n_distractor_views"],
            "empty_views": figures["n_empty_views"],
            "misses": [
                {"distance_m": round(r.distance_m, 3), "reason": r.reason}
                for r in records
                if r.kind == "can" and r.error_mm != r.error_mm and not r.false
            ],
            "seconds": round(time.monotonic() - started, 1),
        }
    )
    return can


def forearm_part(args: argparse.Namespace) -> dict[str, Any]:
    """The forearm's figures, and ``forearm_tracking`` under ``tracking``."""
    if args.forearm_views <= 0:
        return {"available": False, "reason": "skipped (--forearm-views 0)"}
    from services.vision.forearm.evaluation import ForearmEvaluationConfig, evaluate_forearm
    from services.vision.model_files import forearm_template

    started = time.monotonic()
    config = ForearmEvaluationConfig(
        views=args.forearm_views,
        sequences=args.forearm_sequences,
        empty_views=args.forearm_empty_views,
        seed=args.seed,  # also seeds the noise model's stream
    )
    evaluation = evaluate_forearm(
        config, progress=lambda line: print(f"  {line}", flush=True), template=forearm_template()
    )
    summary = evaluation.summary()
    forearm = dict(summary["forearm"])
    forearm.update(
        {
            "tracking": summary["forearm_tracking"],
            "distance_m": summary.get("distance_m"),
            "false_detections": summary["false_detections"],
            "false_detections_coarse_crop": summary["false_detections_coarse_crop"],
            "empty_views": summary["empty_views"],
            "seconds": round(time.monotonic() - started, 1),
        }
    )
    return forearm
