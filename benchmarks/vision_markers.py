"""Accuracy of the HMD marker pipeline against the simulator's ground truth (noise model on).

Seeded head-camera views of the user's HMD marker at 0.8-1.3 m, up to 30° off its normal,
rendered with ``HeadCamera``, passed through the camera noise model, then through the marker
pipeline with depth fusion (``marker``) and, as the baseline, without it (``marker_pnp``: IPPE
with sub-pixel corners); seeded views without the marker count false detections. A second
condition turns the head at ``--moving-radps`` during the exposure (motion blur).

``--wire`` passes every noisy frame through what the camera publishes and vision decodes
(``services.image_codec``: JPEG colour at ``--jpeg-quality``, 16-bit PNG millimetre depth, and
the JSON of ``foxglove.CompressedImage``), so the figures are those of frames off the bus; without
it the pipeline sees the noise model's arrays directly (as before the camera compressed).

    python benchmarks/vision_markers.py [--views 300] [--empty-views 100] [--seed 0]
        [--distance 0.8 1.3] [--bearing-deg 30] [--moving-radps 0.3] [--json PATH] [--png PATH]
        [--wire [--jpeg-quality 90]] [--no-depth-lattice]
"""

from __future__ import annotations

import argparse
import json
import os
from collections.abc import Callable
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np

import services.vision.marker_evaluation as marker_evaluation
from services.vision.marker_evaluation import MarkerEvaluationConfig, evaluate_markers
from services.vision.marker_plot import plot_marker_errors
from services.vision.markers import MarkerConfig

RESULTS = Path(__file__).resolve().parent / "results"
DEFAULT_JSON = RESULTS / "vision_markers.json"
DEFAULT_PNG = Path("out") / "vision_markers_error_vs_distance.png"
TARGETS = {"median_mm": 5.0, "p95_mm": 5.0, "median_deg": 1.0, "p95_deg": 1.0}


def through_the_wire(
    noise: Callable[..., tuple[np.ndarray, np.ndarray]], quality: int, parts: str = "both"
) -> Callable[..., object]:
    """``noise`` followed by the camera's encoding and vision's decoding (a JSON round trip) of
    ``parts``: ``rgb``, ``depth`` or ``both``."""
    from schemas.base import Header
    from schemas.foxglove import CompressedImage
    from services.image_codec import compressed_depth, compressed_rgb, decode_depth_m, decode_rgb

    def apply(*args: object, **kwargs: object) -> tuple[np.ndarray, np.ndarray]:
        rgb, depth = noise(*args, **kwargs)
        header = Header(stamp_ns=0, frame_id="head_camera_optical")
        colour = CompressedImage.model_validate_json(compressed_rgb(header, rgb, quality).model_dump_json())
        metric = CompressedImage.model_validate_json(compressed_depth(header, depth).model_dump_json())
        return (
            decode_rgb(colour) if parts in ("rgb", "both") else rgb,
            decode_depth_m(metric) if parts in ("depth", "both") else depth,
        )

    return apply


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--views", type=int, default=300, help="seeded views of the marker")
    parser.add_argument("--empty-views", type=int, default=100, help="seeded views without the marker")
    parser.add_argument("--seed", type=int, default=0, help="seeds the poses and the camera noise")
    parser.add_argument("--distance", type=float, nargs=2, default=(0.8, 1.3), help="camera-marker range [m]")
    parser.add_argument("--bearing-deg", type=float, default=30.0, help="view direction off the marker normal, ± [deg]")
    parser.add_argument(
        "--moving-radps", type=float, default=0.3, help="head turn rate of the blurred condition; 0 = skip"
    )
    parser.add_argument("--json", type=Path, default=DEFAULT_JSON, help=f"figures (default {DEFAULT_JSON})")
    parser.add_argument("--png", type=Path, default=DEFAULT_PNG, help=f"error against distance (default {DEFAULT_PNG})")
    parser.add_argument("--wire", action="store_true", help="frames as the camera publishes them (see above)")
    parser.add_argument("--jpeg-quality", type=int, default=90, help="JPEG quality with --wire")
    parser.add_argument(
        "--wire-parts", choices=["both", "rgb", "depth"], default="both", help="which images go through the wire"
    )
    parser.add_argument(
        "--no-depth-lattice",
        action="store_true",
        help="fit the marker plane to the depths as received (no snapping back onto the sensor's lattice)",
    )
    args = parser.parse_args(argv)
    markers = MarkerConfig(depth_lattice_per_inverse_m=None) if args.no_depth_lattice else MarkerConfig()
    if args.wire:  # the evaluation calls the noise model by this name: wrap it
        marker_evaluation.apply_camera_noise = through_the_wire(  # type: ignore[assignment]
            marker_evaluation.apply_camera_noise, args.jpeg_quality, args.wire_parts
        )

    still = evaluate_markers(
        MarkerEvaluationConfig(
            views=args.views,
            empty_views=args.empty_views,
            seed=args.seed,
            distance_m=tuple(args.distance),
            bearing_deg=args.bearing_deg,
            markers=markers,
        ),
        progress=print,
    )
    figures = still.summary()
    conditions = {"marker": figures["marker"], "marker_pnp": figures["marker_pnp"]}
    if args.moving_radps > 0:
        moving = evaluate_markers(
            MarkerEvaluationConfig(
                views=args.views,
                empty_views=0,
                seed=args.seed + 1,
                distance_m=tuple(args.distance),
                bearing_deg=args.bearing_deg,
                angular_speed_radps=args.moving_radps,
                markers=markers,
            ),
            progress=print,
        )
        figures["marker_moving"] = moving.summary()["marker"] | {"angular_speed_radps": args.moving_radps}
        conditions["marker_moving"] = figures["marker_moving"]
    figures["targets"] = TARGETS
    figures["seed"] = args.seed
    figures["depth_lattice"] = markers.depth_lattice_per_inverse_m
    figures["wire"] = {"jpeg_quality": args.jpeg_quality, "parts": args.wire_parts} if args.wire else None
    figures["conditions"] = {"distance_m": list(args.distance), "bearing_deg": args.bearing_deg}
    figures["seconds"] = round(still.seconds, 1)

    print(f"\n{'condition':<15}{'median mm':>10}{'p95 mm':>9}{'median °':>10}{'p95 °':>8}{'found':>7}")
    for name, row in conditions.items():
        print(
            f"{name:<15}{row['median_mm']:>10}{row['p95_mm']:>9}{row['median_deg']:>10}{row['p95_deg']:>8}"
            f"{row['detection_rate']:>7}"
        )
    print(
        f"{'target':<15}{TARGETS['median_mm']:>10}{TARGETS['p95_mm']:>9}{TARGETS['median_deg']:>10}{TARGETS['p95_deg']:>8}"
    )
    print(f"false detections: {figures['false_detections']} in {figures['empty_views']} views without the marker")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(figures, indent=2) + "\n")
    print(f"wrote {args.json}")
    print(f"wrote {plot_marker_errors(still, args.png)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
