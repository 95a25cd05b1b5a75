"""Composing the HMD view: stimuli drawn at their flicker luminance over the background."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from schemas.base import Header
from schemas.bci import Stimulus
from schemas.foxglove import RawImage
from services.ui.camera import CameraImageError, plain_background, rgb_from_raw
from services.ui.compose import OBJECT_MAX_ALPHA, compose_view, encode_jpeg, shape_polygon
from services.ui.flicker import luminance
from services.ui.layout import place
from services.ui.stimulus_file import load_menu

ARROWS = load_menu("compose/scenarios/bci_directions.yaml").sets["default"]
W, H = 640, 480


def centre_of(stimulus_id: str, stimuli: tuple[Stimulus, ...] = ARROWS) -> tuple[int, int]:
    placement = next(p for p in place(stimuli, W, H) if p.stimulus_id == stimulus_id)
    polygon = shape_polygon(placement.shape, placement.region) if placement.shape != "box" else None
    x, y, w, h = placement.region
    cx, cy = x + w // 2, y + h // 2
    if polygon is not None:
        assert cv2.pointPolygonTest(polygon.reshape(-1, 1, 2), (cx, cy), False) > 0
    return cx, cy


@pytest.mark.parametrize("t_s", [0.0, 0.05, 0.2, 0.7, 1.3])
def test_each_arrow_shows_its_luminance_at_sim_time(t_s: float) -> None:
    image = compose_view(plain_background(W, H), ARROWS, t_s, 60.0)
    for stimulus in ARROWS:
        cx, cy = centre_of(stimulus.id)
        expected = round(255 * luminance(t_s, stimulus.frequency_hz, stimulus.phase_rad, 60.0))
        assert tuple(image[cy, cx]) == (expected, expected, expected), stimulus.id


def test_object_overlay_brightens_with_luminance_and_keeps_the_object_visible() -> None:
    can = Stimulus(id="can", frequency_hz=6.0, kind="object", target="can", region=[300, 200, 60, 80])
    background = np.zeros((H, W, 3), np.uint8)
    background[:, :, 0] = 100  # a reddish object
    for t_s in (0.0, 1 / 60, 0.1, 0.125, 0.3):
        alpha = OBJECT_MAX_ALPHA * luminance(t_s, 6.0, 0.0, 60.0)
        pixel = compose_view(background, [can], t_s, 60.0)[240, 330].astype(float)
        assert pixel == pytest.approx([100 * (1 - alpha) + 255 * alpha, 255 * alpha, 255 * alpha], abs=1.0)
        assert pixel[0] > pixel[1]  # the object's tint shows through the overlay


def test_compose_leaves_the_background_alone_and_checks_it() -> None:
    background = plain_background(W, H)
    before = background.copy()
    compose_view(background, ARROWS, 0.1, 60.0, hud_text="t 0.1 s")
    assert np.array_equal(background, before)
    with pytest.raises(ValueError, match=r"\(H, W, 3\) uint8 RGB"):
        compose_view(np.zeros((H, W), np.uint8), ARROWS, 0.0, 60.0)


def test_arrows_sit_inside_the_view_without_overlapping() -> None:
    placements = place(ARROWS, W, H)
    assert [p.shape for p in placements] == ["arrow_up", "arrow_left", "arrow_right", "octagon"]
    masks = []
    for p in placements:
        x, y, w, h = p.region
        assert x >= 0 and y >= 0 and x + w <= W and y + h <= H
        mask = np.zeros((H, W), bool)
        mask[y : y + h, x : x + w] = True
        masks.append(mask)
    assert int(np.sum(masks, axis=0).max()) == 1


def test_arrows_point_the_right_way() -> None:
    region = (0, 0, 100, 100)
    tips = {shape: shape_polygon(shape, region)[0] for shape in ("arrow_up", "arrow_right", "arrow_down", "arrow_left")}
    assert tuple(tips["arrow_up"]) == (50, 0)
    assert tuple(tips["arrow_right"]) == (100, 50)
    assert tuple(tips["arrow_down"]) == (50, 100)
    assert tuple(tips["arrow_left"]) == (0, 50)


def raw(encoding: str, data: bytes, width: int = 2, height: int = 1, step: int | None = None) -> RawImage:
    header = Header(stamp_ns=0, frame_id="camera")
    bpp = {"rgb8": 3, "bgr8": 3, "mono8": 1, "16UC1": 2}[encoding]
    return RawImage(
        **RawImage.stamp_fields(header),
        width=width,
        height=height,
        encoding=encoding,  # type: ignore[arg-type]
        step=step or width * bpp,
        data=data,
    )


def test_camera_images_convert_to_rgb() -> None:
    assert rgb_from_raw(raw("rgb8", bytes([1, 2, 3, 4, 5, 6]))).tolist() == [[[1, 2, 3], [4, 5, 6]]]
    assert rgb_from_raw(raw("bgr8", bytes([1, 2, 3, 4, 5, 6]))).tolist() == [[[3, 2, 1], [6, 5, 4]]]
    assert rgb_from_raw(raw("mono8", bytes([7, 9, 0, 0]), step=4)).tolist() == [[[7, 7, 7], [9, 9, 9]]]
    with pytest.raises(CameraImageError, match="'16UC1' is not rgb8, bgr8 or mono8: it cannot be shown"):
        rgb_from_raw(raw("16UC1", bytes(4)))


def test_jpeg_round_trip_keeps_the_picture() -> None:
    image = compose_view(plain_background(W, H), ARROWS, 0.3, 60.0)
    bgr = cv2.imdecode(np.frombuffer(encode_jpeg(image, 90), np.uint8), cv2.IMREAD_COLOR)
    assert bgr is not None
    decoded = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
    assert decoded.shape == image.shape
    assert np.abs(decoded.astype(int) - image.astype(int)).mean() < 3
