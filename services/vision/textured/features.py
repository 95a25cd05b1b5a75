"""SIFT keypoints and descriptors, and the ratio-test matching of a query image against a model.

Descriptors are RootSIFT (Arandjelović & Zisserman 2012: L1-normalise, square root), which makes
Euclidean matching behave as the Hellinger kernel and matches better than raw SIFT for the same
cost. Matching is Lowe's ratio test on the two nearest model descriptors.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

DEFAULT_CONTRAST_THRESHOLD = 0.02
"""SIFT's contrast threshold (OpenCV's default 0.04 finds too few keypoints on a can 1 m away)."""


@dataclass(frozen=True)
class Keypoints:
    """Keypoint positions ``pixels`` (n, 2) [px] (x right, y down, in the full image) with their
    RootSIFT ``descriptors`` (n, 128) float32 and SIFT ``sizes`` (n,) [px]."""

    pixels: np.ndarray
    descriptors: np.ndarray
    sizes: np.ndarray

    def __len__(self) -> int:
        return int(self.pixels.shape[0])


def make_sift(contrast_threshold: float = DEFAULT_CONTRAST_THRESHOLD) -> cv2.SIFT:
    """OpenCV's SIFT with its defaults but ``contrast_threshold``."""
    return cv2.SIFT_create(contrastThreshold=contrast_threshold)  # type: ignore[attr-defined]


def root_sift(descriptors: np.ndarray) -> np.ndarray:
    """RootSIFT of SIFT descriptors (n, 128): L1-normalised, then the element-wise square root."""
    d = np.asarray(descriptors, np.float32)
    return np.sqrt(d / np.maximum(d.sum(axis=1, keepdims=True), 1e-12)).astype(np.float32)


def extract(
    sift: cv2.SIFT, gray: np.ndarray, mask: np.ndarray | None = None, scale: float = 1.0, offset_px=(0, 0)
) -> Keypoints:
    """Keypoints of ``gray`` (uint8, (H, W)), optionally only where ``mask`` (uint8, (H, W)) is
    non-zero. ``gray`` may be a crop of the full image resized by ``scale``, whose top-left corner
    is at ``offset_px`` (x, y) [px] in the full image: pixels are returned in full-image coordinates."""
    keypoints, descriptors = sift.detectAndCompute(gray, mask)
    if descriptors is None or not keypoints:
        return Keypoints(np.zeros((0, 2)), np.zeros((0, 128), np.float32), np.zeros(0))
    pixels = np.array([k.pt for k in keypoints], float) / scale + np.asarray(offset_px, float)
    sizes = np.array([k.size for k in keypoints], float) / scale
    return Keypoints(pixels, root_sift(descriptors), sizes)


class RatioMatcher:
    """Lowe's ratio test against a fixed set of model descriptors (exact nearest neighbours).

    A match is kept when its nearest model descriptor is closer than ``ratio`` times the nearest
    one that belongs to *another place* on the object. The model holds several descriptors of the
    same surface point (seen from neighbouring views); comparing against those would reject the
    best matches, so when ``model_points`` (n, 3) [m] are given, neighbours within
    ``distinct_m`` [m] of the nearest one's point are skipped (among the ``k`` nearest).
    Neighbours are found by FLANN's randomised k-d trees (4 trees, 64 checks): ten times faster
    than brute force on 6180 model descriptors; it found the same nearest neighbour as brute force
    for each of 600 perturbed model descriptors tried, and the same result run after run (FLANN
    seeds its trees itself).
    """

    def __init__(
        self,
        model_descriptors: np.ndarray,
        ratio: float = 0.8,
        model_points: np.ndarray | None = None,
        distinct_m: float = 0.01,
        k: int = 8,
    ) -> None:
        if not 0.0 < ratio < 1.0:
            raise ValueError(f"ratio must be in (0, 1), got {ratio}")
        self.ratio = ratio
        self.model_descriptors = np.ascontiguousarray(model_descriptors, np.float32)
        self.model_points = None if model_points is None else np.asarray(model_points, float)
        self.distinct_m = distinct_m
        self.k = k
        self._matcher = cv2.FlannBasedMatcher({"algorithm": 1, "trees": 4}, {"checks": 64})
        self._matcher.add([self.model_descriptors])
        self._matcher.train()

    def match(self, query: Keypoints) -> tuple[np.ndarray, np.ndarray]:
        """``(query_index, model_index)``, each (m,) int, of the matches that pass the ratio test."""
        if len(query) == 0 or len(self.model_descriptors) < 2:
            return np.zeros(0, int), np.zeros(0, int)
        k = min(self.k if self.model_points is not None else 2, len(self.model_descriptors))
        rows = [
            n for n in self._matcher.knnMatch(np.ascontiguousarray(query.descriptors, np.float32), k=k) if len(n) == k
        ]
        if not rows:
            return np.zeros(0, int), np.zeros(0, int)
        index = np.array([[m.trainIdx for m in n] for n in rows])  # (m, k), nearest first
        distance = np.array([[m.distance for m in n] for n in rows])
        query_index = np.array([n[0].queryIdx for n in rows])
        if self.model_points is None:
            other = np.ones(index.shape, bool)
        else:  # neighbours that belong to another place than the nearest one
            gap = np.linalg.norm(self.model_points[index] - self.model_points[index[:, :1]], axis=2)
            other = gap > self.distinct_m
        other[:, 0] = False
        has_other = other.any(axis=1)
        second = np.where(has_other, distance[np.arange(len(rows)), np.argmax(other, axis=1)], np.inf)
        keep = distance[:, 0] < self.ratio * second
        kept = list(zip(query_index[keep], index[keep, 0], strict=True))
        if not kept:
            return np.zeros(0, int), np.zeros(0, int)
        q, m = np.array(kept, int).T
        return q, m
