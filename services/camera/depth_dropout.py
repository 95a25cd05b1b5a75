"""Where a structured-light sensor has no depth reading (it reports 0 there).

- **Projector shadow**: the projector sits ``projector_baseline_m`` along +x of the optical
  frame, so a foreground edge hides the pattern from the background just left of it, over
  ``f·b·(1/Z_near − 1/Z_far)`` pixels (the well-known band beside objects in Kinect images).
- **Depth edges**: pixels next to a depth jump mix two surfaces and lose the speckle match.
- **Dark surfaces**: infrared-absorbing (dark) material returns too little of the pattern.
- **Grazing surfaces**: the pattern is stretched beyond matching as the incidence angle nears
  90° (Nguyen, Izadi & Lovell 2012 see the noise explode beyond ~70°).
- **Range**: nearer than ``min_range_m`` or farther than ``max_range_m``.
"""

from __future__ import annotations

import cv2
import numpy as np

from services.camera.noise_config import CameraNoiseConfig


def projector_shadow(depth_m: np.ndarray, focal_px: float, baseline_m: float) -> np.ndarray:
    """Pixels (H, W, bool) of ``depth_m`` (H, W) [m] the projector at ``+baseline_m`` along x
    cannot light: a point is lit only if no point to its right reaches the projector's image
    at or left of it (its projector column ``u − f·b/Z`` must stay the row's running minimum
    from the right)."""
    width = depth_m.shape[1]
    if baseline_m <= 0:
        return np.zeros(depth_m.shape, bool)
    # in the transposed (W, H) layout, the running minimum along a row is one vectorised pass per
    # column; float32 (a column index to ~1e-4 px)
    depth_t = cv2.transpose(np.ascontiguousarray(depth_m, dtype=np.float32))
    valid_t = depth_t > 0
    projector_u = np.divide(np.float32(focal_px * baseline_m), depth_t, out=np.zeros_like(depth_t), where=valid_t)
    np.subtract(np.arange(width, dtype=np.float32)[:, None], projector_u, out=projector_u)
    projector_u[~valid_t] = np.inf
    right_of = np.empty_like(projector_u)  # right_of[u] = min of projector_u over the columns right of u
    right_of[-1] = np.inf
    np.minimum.accumulate(projector_u[:0:-1], axis=0, out=right_of[-2::-1])
    right_of += np.float32(0.5)
    shadow_t = valid_t & (projector_u > right_of)
    shadow: np.ndarray = cv2.transpose(shadow_t.view(np.uint8)).view(bool)
    return shadow


def depth_edges(depth_m: np.ndarray, jump_m: float) -> np.ndarray:
    """Pixels (H, W, bool) with a 4-neighbour more than ``jump_m`` [m] nearer or farther
    (or a neighbour without reading)."""
    edge = np.zeros(depth_m.shape, bool)
    vertical = np.abs(np.diff(depth_m, axis=0)) > jump_m
    horizontal = np.abs(np.diff(depth_m, axis=1)) > jump_m
    edge[1:, :] |= vertical
    edge[:-1, :] |= vertical
    edge[:, 1:] |= horizontal
    edge[:, :-1] |= horizontal
    return edge & (depth_m > 0)


def luminance(rgb: np.ndarray) -> np.ndarray:
    """Relative luminance (H, W) float32 in [0, 1] of ``rgb`` (H, W, 3) uint8 (Rec. 601 weights)."""
    weights = np.array([[0.299, 0.587, 0.114]], np.float32) / np.float32(255.0)
    return cv2.transform(rgb.astype(np.float32), weights)


def dropout_probability(
    luminance_01: np.ndarray, incidence_rad: np.ndarray, edge: np.ndarray, config: CameraNoiseConfig
) -> np.ndarray:
    """Chance (H, W) float32 in [0, 1] that a pixel has no reading, from its luminance (H, W)
    [0-1], incidence angle (H, W) [rad] and depth-edge flag (H, W): the three causes independent."""
    # P(reading) = (1 − dark)·(1 − grazing)·(1 − edge); each factor in place, float32
    kept = luminance_01 * np.float32(-1.0 / max(config.dark_luminance, 1e-6))
    kept += np.float32(1.0)
    np.clip(kept, 0.0, 1.0, out=kept)
    kept *= np.float32(-config.dark_dropout_probability)
    kept += np.float32(1.0)  # 1 − dark
    start, end = np.deg2rad(config.grazing_start_deg), np.deg2rad(config.grazing_end_deg)
    grazing = incidence_rad - np.float32(start)
    grazing *= np.float32(1.0 / (end - start))
    np.clip(grazing, 0.0, 1.0, out=grazing)
    np.subtract(np.float32(1.0), grazing, out=grazing)
    kept *= grazing
    kept[edge] *= np.float32(1.0 - config.edge_dropout_probability)
    return np.subtract(np.float32(1.0), kept, out=kept)


def out_of_range(depth_m: np.ndarray, config: CameraNoiseConfig) -> np.ndarray:
    """Pixels (H, W, bool) outside the sensor's working range."""
    return (depth_m < config.min_range_m) | (depth_m > config.max_range_m)
