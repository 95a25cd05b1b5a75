"""The learned can model: RootSIFT descriptors, each with its 3-D point on the can's surface.

Built offline from rendered views of the can alone (:mod:`.can_views`): every keypoint that falls
on the can's side is back-projected with the rendered depth and the known camera pose into the
can frame (origin at the centre, z along the axis, label column 0 at +x) and snapped onto the
cylinder of the can's radius. The label image travels with the model: the detector checks a
pose hypothesis against it (:mod:`.verify`). Saved as a versioned ``.npz``::

    python -m services.vision.textured.model --out out/can_model.npz [--views 240 --seed 0]
"""

from __future__ import annotations

import argparse
import os
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from services.vision.textured.can_views import RenderedView, render_views, seeded_viewpoints
from services.vision.textured.features import DEFAULT_CONTRAST_THRESHOLD, extract, make_sift
from sim import layout as L
from sim.textures import can_label_texture

MODEL_FORMAT_VERSION = 1
"""Bumped whenever the file's fields or their meaning change; a file of another version is refused."""
CAN_OBJECT_ID = "can"
SURFACE_TOLERANCE_M = 0.004
"""A back-projected keypoint is kept only within this distance of the can's side [m]."""
DEPTH_STEP_TOLERANCE_M = 0.004
"""... and only where the depth of its 3x3 neighbourhood spans less than this [m] (no silhouette edge)."""


class ModelFileError(ValueError):
    """The model file is missing, of another format version, or malformed."""


@dataclass(frozen=True)
class CanFeatureModel:
    """Descriptors ``descriptors`` (n, 128) float32 and their points ``points_can`` (n, 3) [m] in
    the can frame; the label image ``label_rgb`` (h, w, 3) uint8 wrapped once round the side
    (column 0 at +x, counter-clockwise seen from +z; row 0 at the top rim); the can's
    ``radius_m`` and ``height_m`` [m]; the SIFT ``contrast_threshold`` the descriptors were made
    with; ``feature_sizes_m`` (n,) [m] each keypoint's SIFT size on the can's surface (its size in
    pixels times its depth over the focal length), from which a match predicts how far the can is."""

    object_id: str
    descriptors: np.ndarray
    points_can: np.ndarray
    feature_sizes_m: np.ndarray
    label_rgb: np.ndarray
    radius_m: float
    height_m: float
    contrast_threshold: float
    n_views: int
    seed: int

    def save(self, path: str | os.PathLike[str]) -> Path:
        out = Path(path)
        out.parent.mkdir(parents=True, exist_ok=True)
        with out.open("wb") as f:
            np.savez_compressed(
                f,
                format_version=np.int64(MODEL_FORMAT_VERSION),
                object_id=np.str_(self.object_id),
                descriptors=self.descriptors.astype(np.float32),
                points_can=self.points_can.astype(np.float64),
                feature_sizes_m=self.feature_sizes_m.astype(np.float64),
                label_rgb=self.label_rgb.astype(np.uint8),
                radius_m=np.float64(self.radius_m),
                height_m=np.float64(self.height_m),
                contrast_threshold=np.float64(self.contrast_threshold),
                n_views=np.int64(self.n_views),
                seed=np.int64(self.seed),
            )
        return out


def load_can_model(path: str | os.PathLike[str]) -> CanFeatureModel:
    """Read a model written by :meth:`CanFeatureModel.save`; :class:`ModelFileError` if it is
    missing, of another format version or lacks a field."""
    file = Path(path)
    if not file.is_file():
        raise ModelFileError(
            f"no can model at {file}: build one with `python -m services.vision.textured.model --out {file}`"
        )
    try:
        with np.load(file, allow_pickle=False) as z:
            fields = {key: z[key] for key in z.files}
    except (OSError, ValueError) as exc:
        raise ModelFileError(f"{file} is not a can model .npz ({exc})") from exc
    version = int(fields.get("format_version", -1))
    if version != MODEL_FORMAT_VERSION:
        raise ModelFileError(
            f"{file} has can-model format version {version}, expected {MODEL_FORMAT_VERSION}: rebuild it with "
            f"`python -m services.vision.textured.model --out {file}`"
        )
    required = (
        "object_id",
        "descriptors",
        "points_can",
        "feature_sizes_m",
        "label_rgb",
        "radius_m",
        "height_m",
        "contrast_threshold",
    )
    missing = [key for key in required if key not in fields]
    if missing:
        raise ModelFileError(f"{file} lacks the fields {missing} of a version-{version} can model")
    descriptors, points, sizes = fields["descriptors"], fields["points_can"], fields["feature_sizes_m"]
    if (
        descriptors.ndim != 2
        or descriptors.shape[1] != 128
        or points.shape != (descriptors.shape[0], 3)
        or sizes.shape != (descriptors.shape[0],)
    ):
        raise ModelFileError(
            f"{file}: descriptors {descriptors.shape}, points {points.shape} and sizes {sizes.shape} "
            "should be (n, 128), (n, 3) and (n,)"
        )
    return CanFeatureModel(
        object_id=str(fields["object_id"]),
        descriptors=descriptors.astype(np.float32),
        points_can=points.astype(np.float64),
        feature_sizes_m=sizes.astype(np.float64),
        label_rgb=fields["label_rgb"].astype(np.uint8),
        radius_m=float(fields["radius_m"]),
        height_m=float(fields["height_m"]),
        contrast_threshold=float(fields["contrast_threshold"]),
        n_views=int(fields.get("n_views", 0)),
        seed=int(fields.get("seed", 0)),
    )


def surface_points(view: RenderedView, pixels: np.ndarray, radius_m: float, height_m: float) -> np.ndarray:
    """Back-project ``pixels`` (n, 2) [px] of ``view`` into the can frame, points (n, 3) [m]
    snapped radially onto the side; rows are NaN where the pixel is off the side or on an edge."""
    k = view.intrinsics
    out = np.full((len(pixels), 3), np.nan)
    h, w = view.depth.shape
    for i, (x, y) in enumerate(pixels):
        u, v = round(x), round(y)
        if not (1 <= u < w - 1 and 1 <= v < h - 1):
            continue
        patch = view.depth[v - 1 : v + 2, u - 1 : u + 2]
        if not np.all(np.isfinite(patch)) or float(patch.max() - patch.min()) > DEPTH_STEP_TOLERANCE_M:
            continue
        z = float(view.depth[v, u])
        camera_point = np.array([(x - k.cx) / k.fx * z, (y - k.cy) / k.fy * z, z])
        p = view.rotation_can_camera @ camera_point + view.position_can_camera
        radial = float(np.hypot(p[0], p[1]))
        if abs(radial - radius_m) > SURFACE_TOLERANCE_M or abs(p[2]) > height_m / 2 - 0.002:
            continue
        out[i] = [p[0] * radius_m / radial, p[1] * radius_m / radial, p[2]]
    return out


def build_can_model(
    n_views: int = 240,
    seed: int = 0,
    label_seed: int = 0,
    contrast_threshold: float = DEFAULT_CONTRAST_THRESHOLD,
    width: int = 640,
    height: int = 480,
    fovy_deg: float = 45.0,
    distance_m: tuple[float, float] = (0.35, 1.2),
) -> CanFeatureModel:
    """Render ``n_views`` seeded views of the can (label of ``label_seed``, as in the room built
    with ``SceneConfig(texture_seed=label_seed)``), keep the keypoints on its side with their 3-D
    points. Deterministic for given arguments."""
    label = can_label_texture(label_seed)
    sift = make_sift(contrast_threshold)
    descriptors, points, sizes = [], [], []
    for view in render_views(
        seeded_viewpoints(n_views, seed, distance_m=distance_m),
        label=label,
        width=width,
        height=height,
        fovy_deg=fovy_deg,
    ):
        gray = cv2.cvtColor(view.rgb, cv2.COLOR_RGB2GRAY)
        mask = np.isfinite(view.depth).astype(np.uint8) * 255
        keypoints = extract(sift, gray, mask)
        p = surface_points(view, keypoints.pixels, L.CAN_RADIUS, L.CAN_HEIGHT)
        ok = np.all(np.isfinite(p), axis=1)
        rows, cols = np.round(keypoints.pixels[ok, 1]).astype(int), np.round(keypoints.pixels[ok, 0]).astype(int)
        descriptors.append(keypoints.descriptors[ok])
        points.append(p[ok])
        sizes.append(keypoints.sizes[ok] * view.depth[rows, cols] / view.intrinsics.fx)
    return CanFeatureModel(
        object_id=CAN_OBJECT_ID,
        descriptors=np.concatenate(descriptors).astype(np.float32),
        points_can=np.concatenate(points),
        feature_sizes_m=np.concatenate(sizes).astype(np.float64),
        label_rgb=label,
        radius_m=L.CAN_RADIUS,
        height_m=L.CAN_HEIGHT,
        contrast_threshold=contrast_threshold,
        n_views=n_views,
        seed=seed,
    )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Learn the can's feature model from rendered views.")
    parser.add_argument("--out", required=True, type=Path, help="the .npz file to write")
    parser.add_argument("--views", type=int, default=240, help="number of rendered views")
    parser.add_argument("--seed", type=int, default=0, help="seed of the viewpoints")
    parser.add_argument("--label-seed", type=int, default=0, help="texture seed of the scene's can")
    args = parser.parse_args(argv)
    os.environ.setdefault("MUJOCO_GL", "egl")
    model = build_can_model(args.views, args.seed, args.label_seed)
    path = model.save(args.out)
    print(f"{path}: {len(model.descriptors)} features from {args.views} views (format version {MODEL_FORMAT_VERSION})")


if __name__ == "__main__":
    main()
