"""Frame-to-frame tracking of the can: search where it was, re-detect in the whole frame when lost.

The can moves little between two frames of a 15 Hz camera, so the next search window is the last
outline shifted by the last image motion of its centre (constant velocity), grown by
``window_margin`` of its size on every side. A window is cheaper than the whole frame (one
enlarged crop instead of a whole-frame pass and up to three windows) and holds fewer false
matches. When the window yields nothing, the whole frame is searched at once (the can may have
jumped: a fast head turn); after ``max_misses`` frames without the can the track is dropped.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from services.sim.camera import Intrinsics
from services.vision.textured.detection import CanDetection, FrameResult
from services.vision.textured.detector import CanDetector

TrackMode = Literal["track", "detect", "lost"]


class CanTracker:
    """Wraps a fitted :class:`~.detector.CanDetector`; ``update`` once per frame, in order.

    State after each update: ``mode_`` how the frame was searched (``"track"``: in the window,
    ``"detect"``: in the whole frame, ``"lost"``: nothing found), ``last_`` the last detection
    (``None`` once the track is dropped), ``misses_`` consecutive frames without the can.
    """

    def __init__(self, detector: CanDetector, window_margin: float = 0.5, max_misses: int = 5) -> None:
        if not hasattr(detector, "model_"):
            raise ValueError("the tracker needs a fitted CanDetector: call detector.fit(model) first")
        self.detector = detector
        self.window_margin = window_margin
        self.max_misses = max_misses
        self.reset()

    def reset(self) -> None:
        self.last_: CanDetection | None = None
        self.velocity_px_: np.ndarray = np.zeros(2)
        self.misses_ = 0
        self.mode_: TrackMode = "lost"

    def predicted_window(self) -> tuple[int, int, int, int] | None:
        """Where the next frame is searched ``(x, y, w, h)`` [px], or ``None`` without a track."""
        if self.last_ is None:
            return None
        x, y, w, h = self.last_.box_xywh
        dx, dy = self.velocity_px_
        side = max(w, h)
        margin = self.window_margin * side + 8
        return int(x + dx - margin), int(y + dy - margin), int(w + 2 * margin), int(h + 2 * margin)

    def update(self, rgb: np.ndarray, depth: np.ndarray, intrinsics: Intrinsics | None) -> FrameResult:
        """Detections of this frame (at most one can), searched as :attr:`mode_` says."""
        window = self.predicted_window()
        result = FrameResult.empty("no track")
        if window is not None and self.last_ is not None:
            result = self.detector.detect(rgb, depth, intrinsics, window, float(self.last_.box_xywh[3]))
            if result.detections:
                self._accept(result.detections[0], "track")
                return result
        if result.refused:
            self._miss()
            return result  # a bad frame: the whole frame would be refused as well
        result = self.detector.detect(rgb, depth, intrinsics)
        if result.detections:
            self._accept(result.detections[0], "detect")
        else:
            self._miss()
        return result

    def _accept(self, detection: CanDetection, mode: TrackMode) -> None:
        if self.last_ is not None and mode == "track":
            self.velocity_px_ = _centre(detection.box_xywh) - _centre(self.last_.box_xywh)
        else:
            self.velocity_px_ = np.zeros(2)
        self.last_, self.misses_, self.mode_ = detection, 0, mode

    def _miss(self) -> None:
        self.misses_ += 1
        self.mode_ = "lost"
        self.velocity_px_ = np.zeros(2)
        if self.misses_ > self.max_misses:
            self.last_ = None


def _centre(box: tuple[int, int, int, int]) -> np.ndarray:
    x, y, w, h = box
    return np.array([x + w / 2.0, y + h / 2.0])
