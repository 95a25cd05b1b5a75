"""The marker detector's search window: while a marker is tracked only a window round its last
box is searched, with the same corners as a whole-image search; a marker that leaves the window
is still found in the same frame; the whole image is searched again every ``full_search_every``."""

from __future__ import annotations

import numpy as np
from vision_synthetic import INTRINSICS, marker_pose, render_marker

from services.vision.markers import MarkerConfig, MarkerDetector


def _frame(offset_px: tuple[float, float], distance_m: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    return render_marker(*marker_pose(distance_m, (10.0, -8.0, 5.0), offset_px))


def _searched_areas(detector: MarkerDetector) -> list[int]:
    """Wraps the detector's search to record the area [px²] of every window it searches."""
    areas: list[int] = []
    search = detector._search

    def recording(rgb: np.ndarray, window: tuple[int, int, int, int] | None) -> list[tuple[int, np.ndarray]]:
        x0, y0, x1, y1 = window if window is not None else (0, 0, rgb.shape[1], rgb.shape[0])
        areas.append((x1 - x0) * (y1 - y0))
        return search(rgb, window)

    detector._search = recording  # type: ignore[method-assign]
    return areas


def test_window_gives_the_whole_image_corners_and_pose() -> None:
    tracking = MarkerDetector()
    everywhere = MarkerDetector(MarkerConfig(full_search_every=0))
    areas = _searched_areas(tracking)
    for step in range(6):
        rgb, depth = _frame((-40.0 + 9.0 * step, 20.0 - 4.0 * step))
        [tracked] = tracking.detect(rgb, depth, INTRINSICS)
        [whole] = everywhere.detect(rgb, depth, INTRINSICS)
        np.testing.assert_allclose(tracked.corners_px, whole.corners_px, atol=1e-3)
        np.testing.assert_allclose(tracked.position_m, whole.position_m, atol=1e-6)
    full = INTRINSICS.width * INTRINSICS.height
    assert areas[0] == full  # nothing tracked yet
    assert all(a < full / 4 for a in areas[1:])  # then only windows, each a fraction of the image


def test_a_marker_that_jumps_out_of_the_window_is_found_in_the_same_frame() -> None:
    detector = MarkerDetector()
    areas = _searched_areas(detector)
    rgb, depth = _frame((-150.0, -100.0))
    [first] = detector.detect(rgb, depth, INTRINSICS)
    rgb, depth = _frame((150.0, 100.0))
    [jumped] = detector.detect(rgb, depth, INTRINSICS)
    assert np.linalg.norm(jumped.bbox_px[:2] - np.asarray(first.bbox_px[:2])) > 200
    full = INTRINSICS.width * INTRINSICS.height
    assert areas == [full, areas[1], full]  # the window missed, so the whole image, same frame
    assert areas[1] < full / 4


def test_the_whole_image_is_searched_every_so_often_and_after_a_loss() -> None:
    detector = MarkerDetector(MarkerConfig(full_search_every=3))
    areas = _searched_areas(detector)
    rgb, depth = _frame((0.0, 0.0))
    for _ in range(7):
        assert len(detector.detect(rgb, depth, INTRINSICS)) == 1
    full = INTRINSICS.width * INTRINSICS.height
    assert [a == full for a in areas] == [True, False, False, False, True, False, False]
    blank = np.full_like(rgb, 110)
    assert detector.detect(blank, depth, INTRINSICS) == []
    assert detector.detect(rgb, depth, INTRINSICS)  # found again by a whole-image search
    assert areas[-3:] == [areas[-3], full, full]  # window, then whole (miss), then whole again
