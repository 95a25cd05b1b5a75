"""The can's outline in the image at a pose, and the box arithmetic of search windows ([px])."""

from __future__ import annotations

import cv2
import numpy as np

from services.sim.camera import Intrinsics

Box = tuple[int, int, int, int]
"""``(x, y, w, h)`` [px], x right, y down."""


def can_outline_pixels(rotation: np.ndarray, t: np.ndarray, k: np.ndarray, radius: float, height: float) -> np.ndarray:
    """Pixels (72, 2) of the can's top and bottom rims at the pose ``rotation``, ``t``."""
    phi = np.linspace(0, 2 * np.pi, 36, endpoint=False)
    rim = np.column_stack([radius * np.cos(phi), radius * np.sin(phi)])
    corners = np.vstack([np.column_stack([rim, np.full(36, z)]) for z in (-height / 2, height / 2)])
    cam = corners @ rotation.T + t
    cam[:, 2] = np.maximum(cam[:, 2], 1e-3)
    return (cam[:, :2] / cam[:, 2:3]) * [k[0, 0], k[1, 1]] + [k[0, 2], k[1, 2]]


def outline_mask(
    rotation: np.ndarray, t: np.ndarray, intrinsics: Intrinsics, radius: float, height: float
) -> np.ndarray:
    uv = can_outline_pixels(rotation, t, intrinsics.matrix(), radius, height)
    mask = np.zeros((intrinsics.height, intrinsics.width), np.uint8)
    hull = cv2.convexHull(np.round(uv).astype(np.int32))
    cv2.fillConvexPoly(mask, hull, 1)
    return mask


def clip_box(box: Box, width: int, height: int) -> Box:
    x, y, w, h = box
    x0, y0 = max(int(x), 0), max(int(y), 0)
    x1, y1 = min(int(x + w), width), min(int(y + h), height)
    return x0, y0, max(x1 - x0, 1), max(y1 - y0, 1)


def grow_box(box: Box, fraction: float) -> Box:
    x, y, w, h = box
    return int(x - fraction * w), int(y - fraction * h), int(w * (1 + 2 * fraction)), int(h * (1 + 2 * fraction))


def in_box(pixels: np.ndarray, box: Box, grow: float) -> np.ndarray:
    x, y, w, h = box
    gx, gy = grow * w, grow * h
    return (
        (pixels[:, 0] >= x - gx)
        & (pixels[:, 0] <= x + w + gx)
        & (pixels[:, 1] >= y - gy)
        & (pixels[:, 1] <= y + h + gy)
    )


def outline_box(rotation: np.ndarray, t: np.ndarray, intrinsics: Intrinsics, radius: float, height: float) -> Box:
    """The box of the can's outline at pose ``rotation`` (3, 3), ``t`` (3,) [m], clipped to the image."""
    uv = can_outline_pixels(rotation, t, intrinsics.matrix(), radius, height)
    x0, y0 = np.floor(uv.min(axis=0)).astype(int)
    x1, y1 = np.ceil(uv.max(axis=0)).astype(int)
    return clip_box((int(x0), int(y0), int(x1 - x0 + 1), int(y1 - y0 + 1)), intrinsics.width, intrinsics.height)
