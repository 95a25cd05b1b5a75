"""Check a pose hypothesis against the can's known label: is this the can, or a can like it?

Features matched on part of a label (another can of the same brand) give a geometrically
consistent pose, so RANSAC alone cannot tell the can from a can that shares part of its artwork.
Given the pose, every visible point of the can's side maps to one pixel of the image and one
pixel of the label; the visible side is cut into cells (two bands, upper and lower half of the
label, by three sectors across the view) and each cell's image intensities are correlated with
the label's (zero-mean normalised cross-correlation, indifferent to shading gain and offset). The
hypothesis passes only if *every* cell correlates: a can that shares the upper band but not the
lower one fails on the lower cells. A cell where the label is plain (its contrast below
:data:`FLAT_LABEL_STD`) carries no pattern to correlate; there the image must be plain too: its
contrast may not exceed what the label's would be under the gain the patterned cells show.
Correlation ignores each cell's brightness, so a plain dark cell would pass for a plain red
one; every cell's mean must also match the label's under one gain for the whole can, within
:data:`BRIGHTNESS_RATIO` (shading across the can stays well inside it).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

BANDS = 2
SECTORS = 3
MIN_SAMPLES_PER_CELL = 12
MIN_CELLS = 5
"""A hypothesis is judged only if this many cells (of BANDS x SECTORS), in both bands, were
compared: a can cut by the image border or hidden in part shows too little to tell it apart."""
FLAT_LABEL_STD = 6.0
"""A label cell with a standard deviation below this [grey levels] is plain."""
BRIGHTNESS_RATIO = (0.6, 1.6)
"""A cell's mean over the label's, divided by the whole can's gain, must lie in this range."""
FLAT_IMAGE_ALLOWANCE = 6.0
"""How much contrast [grey levels] the image may show over a plain label cell beyond the gain."""
MAX_VIEW_ANGLE_RAD = np.deg2rad(70.0)
"""Surface points seen more obliquely than this are not compared (foreshortened, blurred)."""
RIM_M = 0.008
"""The rims (plain metal) are left out of the comparison [m]."""


@dataclass(frozen=True)
class Verification:
    """``cell_scores`` (BANDS, SECTORS) ZNCC per cell (NaN where too few samples were visible);
    ``score`` the smallest of them (−1 if fewer than :data:`MIN_CELLS` cells could be compared)."""

    cell_scores: np.ndarray
    score: float


def verify_label(
    gray: np.ndarray,
    label_gray: np.ndarray,
    rotation_camera_can: np.ndarray,
    position_camera_can: np.ndarray,
    camera_matrix: np.ndarray,
    radius_m: float,
    height_m: float,
) -> Verification:
    """Correlate ``gray`` (uint8, (H, W)) with ``label_gray`` (uint8, (h, w), wrapped once round
    the side, column 0 at the can's +x, counter-clockwise seen from +z, row 0 at the top rim) at
    the pose of the can in the optical frame (``rotation_camera_can`` (3, 3), ``position_camera_can``
    (3,) [m]); ``camera_matrix`` (3, 3) [px]."""
    h_img, w_img = gray.shape
    r, t, k = rotation_camera_can, np.asarray(position_camera_can, float), camera_matrix
    camera_in_can = -r.T @ t
    distance = float(np.linalg.norm(t))
    pixel_m = distance / k[0, 0]  # size of an image pixel on the can [m]
    n_phi = int(np.clip(2 * np.pi * radius_m / pixel_m, 60, 720))
    n_z = int(np.clip((height_m - 2 * RIM_M) / pixel_m, 10, 200))
    phi = np.linspace(0.0, 2 * np.pi, n_phi, endpoint=False)
    normals = np.column_stack([np.cos(phi), np.sin(phi), np.zeros(n_phi)])
    # visible: the normal faces the camera within MAX_VIEW_ANGLE_RAD
    to_camera = camera_in_can[None, :] - radius_m * normals
    cos_view = np.sum(normals * to_camera, axis=1) / np.linalg.norm(to_camera, axis=1)
    visible = cos_view > np.cos(MAX_VIEW_ANGLE_RAD)
    scores = np.full((BANDS, SECTORS), np.nan)
    if visible.sum() < 3:
        return Verification(scores, -1.0)
    phi_v = phi[visible]
    z = np.linspace(height_m / 2 - RIM_M, -height_m / 2 + RIM_M, n_z)
    pp, zz = np.meshgrid(phi_v, z)
    points = np.stack([radius_m * np.cos(pp), radius_m * np.sin(pp), zz], axis=-1).reshape(-1, 3)
    cam = points @ r.T + t
    in_front = cam[:, 2] > 1e-3
    uv = (cam[:, :2] / np.maximum(cam[:, 2:3], 1e-3)) * [k[0, 0], k[1, 1]] + [k[0, 2], k[1, 2]]
    inside = in_front & (uv[:, 0] >= 0) & (uv[:, 0] <= w_img - 1) & (uv[:, 1] >= 0) & (uv[:, 1] <= h_img - 1)
    # the label, blurred to the image's resolution on the can
    h_lab, w_lab = label_gray.shape
    label_px_per_image_px = w_lab / (2 * np.pi * radius_m) * pixel_m
    sigma = max(0.5 * label_px_per_image_px, 0.1)
    label, pad = _blurred_label(label_gray, round(sigma, 1))
    lu = (pp.reshape(-1) / (2 * np.pi)) * w_lab + pad
    lv = (height_m / 2 - zz.reshape(-1)) / height_m * (h_lab - 1)
    label_values = cv2.remap(
        label,
        lu.astype(np.float32)[None, :],
        lv.astype(np.float32)[None, :],
        cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_REFLECT,
    ).ravel()
    image_values = cv2.remap(
        gray.astype(np.float32),
        uv[:, 0].astype(np.float32)[None, :],
        uv[:, 1].astype(np.float32)[None, :],
        cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_REPLICATE,
    ).ravel()
    # cells: label band (upper / lower half) x sector of the visible span, left to right
    band = (zz.reshape(-1) < 0).astype(int)
    order = _sector_index(pp.reshape(-1), phi_v)
    flat: list[tuple[int, int, float, float]] = []
    gains: list[float] = []
    for b in range(BANDS):
        for s in range(SECTORS):
            cell = inside & (band == b) & (order == s)
            if cell.sum() < MIN_SAMPLES_PER_CELL:
                continue
            label_std, image_std = float(label_values[cell].std()), float(image_values[cell].std())
            if label_std < FLAT_LABEL_STD:
                flat.append((b, s, label_std, image_std))
                continue
            scores[b, s] = _zncc(image_values[cell], label_values[cell])
            gains.append(image_std / label_std)
    gain = float(np.median(gains)) if gains else 1.0
    for b, s, label_std, image_std in flat:
        scores[b, s] = 1.0 if image_std <= gain * label_std + FLAT_IMAGE_ALLOWANCE else 0.0
    seen = inside & np.isin(band * SECTORS + order, np.flatnonzero(np.isfinite(scores.ravel())))
    if seen.any():
        brightness_gain = float(image_values[seen].sum() / max(label_values[seen].sum(), 1e-6))
        lo, hi = BRIGHTNESS_RATIO
        for b in range(BANDS):
            for s in range(SECTORS):
                cell = inside & (band == b) & (order == s)
                if not np.isfinite(scores[b, s]):
                    continue
                ratio = float(image_values[cell].mean()) / max(brightness_gain * float(label_values[cell].mean()), 1e-6)
                if not lo <= ratio <= hi:
                    scores[b, s] = min(scores[b, s], 0.0)
    compared = np.isfinite(scores)
    if compared.sum() < MIN_CELLS or not compared.any(axis=1).all():
        return Verification(scores, -1.0)
    return Verification(scores, float(scores[compared].min()))


_BLUR_CACHE: dict[tuple[int, tuple[int, ...], float], tuple[np.ndarray, int]] = {}


def _blurred_label(label_gray: np.ndarray, sigma: float) -> tuple[np.ndarray, int]:
    """The label blurred by ``sigma`` [label px], padded by wrapping round the can (cached)."""
    key = (id(label_gray), label_gray.shape, sigma)
    if key not in _BLUR_CACHE:
        if len(_BLUR_CACHE) > 64:
            _BLUR_CACHE.clear()
        pad = int(np.ceil(4 * sigma)) + 2
        wrapped = np.pad(label_gray.astype(np.float32), ((0, 0), (pad, pad)), mode="wrap")
        _BLUR_CACHE[key] = (cv2.GaussianBlur(wrapped, (0, 0), max(sigma, 0.1), borderType=cv2.BORDER_REFLECT), pad)
    return _BLUR_CACHE[key]


def _sector_index(phi: np.ndarray, visible_phi: np.ndarray) -> np.ndarray:
    """Which of :data:`SECTORS` equal parts of the visible angular span each ``phi`` [rad] falls in."""
    # the visible span is one contiguous arc: measure angles from its circular mean
    mean = np.arctan2(np.sin(visible_phi).mean(), np.cos(visible_phi).mean())
    offset = np.angle(np.exp(1j * (phi - mean)))
    offsets = np.angle(np.exp(1j * (visible_phi - mean)))
    lo, hi = offsets.min(), offsets.max()
    return np.clip(((offset - lo) / max(hi - lo, 1e-9) * SECTORS).astype(int), 0, SECTORS - 1)


def _zncc(a: np.ndarray, b: np.ndarray) -> float:
    a = a - a.mean()
    b = b - b.mean()
    denom = float(np.sqrt((a @ a) * (b @ b)))
    return float(a @ b) / denom if denom > 1e-6 else 0.0
