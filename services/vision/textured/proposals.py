"""Where in a frame to look closely: windows proposed by the matches of a quick whole-frame pass.

A can a metre away is 30-40 px wide; SIFT on the frame as it is finds only a handful of correct
matches on it, too few among the background's false matches for RANSAC, and enlarging the whole
frame multiplies the false matches too. So a first pass matches the frame as it is, and every
match votes for where the can is and how large it looks: the keypoint's size in pixels against
the matched feature's size on the can [m] gives the can's distance, hence its height in the image
(scale-consistent voting, after Lowe 2004's Hough step). The densest places become windows, which
the detector enlarges so that the can in them is about as large as in the learned views.
"""

from __future__ import annotations

import numpy as np

Box = tuple[int, int, int, int]


def propose_windows(
    pixels: np.ndarray,
    query_sizes_px: np.ndarray,
    model_sizes_m: np.ndarray,
    focal_px: float,
    can_height_m: float,
    image_size: tuple[int, int],
    max_windows: int = 3,
    cell_px: int = 24,
    min_votes: int = 3,
) -> list[tuple[Box, float]]:
    """Up to ``max_windows`` search windows ``((x, y, w, h), predicted can height [px])``, the most
    voted first, from matches at ``pixels`` (m, 2) [px] whose keypoints are ``query_sizes_px``
    (m,) [px] and whose model features are ``model_sizes_m`` (m,) [m]; ``image_size`` (width,
    height) [px]. A window needs ``min_votes`` matches within one can height of its centre."""
    width, height = image_size
    if len(pixels) < min_votes:
        return []
    distance = model_sizes_m * focal_px / np.maximum(query_sizes_px, 1e-3)
    can_px = np.clip(can_height_m * focal_px / np.maximum(distance, 0.05), 30.0, 400.0)
    grid_w, grid_h = width // cell_px + 1, height // cell_px + 1
    votes = np.zeros((grid_h, grid_w))
    cx = np.clip((pixels[:, 0] // cell_px).astype(int), 0, grid_w - 1)
    cy = np.clip((pixels[:, 1] // cell_px).astype(int), 0, grid_h - 1)
    np.add.at(votes, (cy, cx), 1.0)
    # a can covers a few cells: sum each cell's 5x5 neighbourhood
    padded = np.pad(votes, 2)
    density = np.zeros_like(votes)
    for dy in range(5):
        for dx in range(5):
            density += padded[dy : dy + grid_h, dx : dx + grid_w]
    windows: list[tuple[Box, float]] = []
    taken = np.zeros(len(pixels), bool)
    for _ in range(max_windows):
        if density.max() < min_votes:
            break
        gy, gx = np.unravel_index(int(np.argmax(density)), density.shape)
        centre = np.array([(gx + 0.5) * cell_px, (gy + 0.5) * cell_px])
        near = (~taken) & (np.linalg.norm(pixels - centre, axis=1) < 2.5 * cell_px)
        if near.sum() < min_votes:
            density[max(gy - 2, 0) : gy + 3, max(gx - 2, 0) : gx + 3] = 0
            continue
        can_height = float(np.median(can_px[near]))
        centre = pixels[near].mean(axis=0)
        side = 1.6 * can_height
        box = (int(centre[0] - side / 2), int(centre[1] - side / 2), int(side), int(side))
        windows.append((_clip(box, width, height), can_height))
        inside = np.linalg.norm(pixels - centre, axis=1) < side / 2
        taken |= inside
        # suppress the cells this window covers
        r = int(np.ceil(side / 2 / cell_px))
        density[max(gy - r, 0) : gy + r + 1, max(gx - r, 0) : gx + r + 1] = 0
    return windows


def _clip(box: Box, width: int, height: int) -> Box:
    x, y, w, h = box
    x0, y0 = max(x, 0), max(y, 0)
    x1, y1 = min(x + w, width), min(y + h, height)
    return x0, y0, max(x1 - x0, 1), max(y1 - y0, 1)
