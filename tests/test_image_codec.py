"""services/image_codec: what the camera encodes, every consumer decodes; depth exactly to the mm."""

from __future__ import annotations

import re

import numpy as np
import pytest

from schemas.base import Header
from schemas.foxglove import CompressedImage, RawImage
from services.image_codec import (
    MAX_DEPTH_MM,
    ImageDecodeError,
    compressed_depth,
    compressed_rgb,
    decode_depth_m,
    decode_depth_mm,
    decode_rgb,
    depth_to_mm,
)

HEADER = Header(stamp_ns=66_666_667, frame_id="head_camera_optical", seq=1)


def noisy_depth(seed: int = 0) -> np.ndarray:
    """(48, 64) metric depth [m] like the sensor's: a slanted floor, noise, holes (0)."""
    rng = np.random.default_rng(seed)
    depth = np.linspace(0.6, 4.5, 48)[:, None] + rng.normal(0, 0.01, (48, 64))
    depth[rng.random((48, 64)) < 0.05] = 0.0
    return depth.astype(np.float32)


def test_depth_comes_back_to_the_millimetre_bit_for_bit() -> None:
    depth = noisy_depth()
    message = compressed_depth(HEADER, depth)
    assert message.format == "png" and message.timestamp.to_ns() == HEADER.stamp_ns
    wire = CompressedImage.model_validate_json(message.model_dump_json())
    mm = decode_depth_mm(wire)
    assert mm.dtype == np.uint16 and np.array_equal(mm, depth_to_mm(depth))
    assert np.abs(decode_depth_m(wire) - depth).max() <= 0.0005 + 1e-6  # rounded to the nearest mm
    assert np.array_equal(decode_depth_m(wire) == 0, depth == 0)  # no reading stays no reading


def test_depth_to_mm_rounds_clips_and_marks_no_reading() -> None:
    depth = np.array([[0.0, 0.0004, 0.0005001, 1.2344, np.nan], [np.inf, -1.0, 70.0, 65.535, 1.0]])
    assert depth_to_mm(depth).tolist() == [[0, 0, 1, 1234, 0], [0, 0, MAX_DEPTH_MM, 65535, 1000]]
    with pytest.raises(ValueError, match=r"must be \(H, W\)"):
        depth_to_mm(np.zeros((2, 2, 1)))


def test_colour_survives_jpeg_closely() -> None:
    yy, xx = np.mgrid[0:48, 0:64]
    rgb = np.stack([xx * 4, yy * 5, (xx + yy) * 2], -1).astype(np.uint8)
    back = decode_rgb(compressed_rgb(HEADER, rgb, quality=90))
    assert back.shape == rgb.shape and back.dtype == np.uint8
    assert np.abs(back.astype(int) - rgb).mean() < 2.0  # RGB order kept (not BGR), little loss


def test_raw_layouts_still_decode() -> None:
    fields = RawImage.stamp_fields(HEADER)
    rgb = RawImage(**fields, width=2, height=1, encoding="bgr8", step=6, data=bytes([1, 2, 3, 4, 5, 6]))
    assert decode_rgb(rgb).tolist() == [[[3, 2, 1], [6, 5, 4]]]
    metres = np.array([[1.5, 0.0]], "<f4")
    depth = RawImage(**fields, width=2, height=1, encoding="32FC1", step=8, data=metres.tobytes())
    assert decode_depth_m(depth).tolist() == [[1.5, 0.0]]
    mm = RawImage(**fields, width=2, height=1, encoding="16UC1", step=4, data=np.array([[1500, 7]], "<u2").tobytes())
    assert decode_depth_mm(mm).tolist() == [[1500, 7]] and decode_depth_m(mm)[0, 0] == pytest.approx(1.5)


@pytest.mark.parametrize(
    ("image", "decoder", "reason"),
    [
        (
            CompressedImage(**CompressedImage.stamp_fields(HEADER), format="jpeg", data=b"nope"),
            decode_rgb,
            "4 bytes do not decode as jpeg",
        ),
        (
            compressed_rgb(HEADER, np.zeros((4, 4, 3), np.uint8)),
            decode_depth_mm,
            "must be a 16-bit PNG, got format 'jpeg'",
        ),
        (
            CompressedImage(
                **CompressedImage.stamp_fields(HEADER),
                format="png",
                data=compressed_rgb(HEADER, np.zeros((4, 4, 3), np.uint8)).data,
            ),
            decode_depth_mm,
            "single-channel 16-bit millimetres, got shape (4, 4, 3) uint8",
        ),
        (
            RawImage(**RawImage.stamp_fields(HEADER), width=1, height=1, encoding="16UC1", step=2, data=b"\0\0"),
            decode_rgb,
            "'16UC1' is not rgb8",
        ),
        (
            RawImage(**RawImage.stamp_fields(HEADER), width=1, height=1, encoding="rgb8", step=3, data=b"\0\0\0"),
            decode_depth_m,
            "32FC1 [m] or 16UC1 [mm]",
        ),
    ],
)
def test_bad_images_are_refused_with_the_reason(image, decoder, reason: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ImageDecodeError, match=re.escape(reason)):
        decoder(image)


def test_an_8_bit_png_is_not_taken_for_depth() -> None:
    import cv2

    png = cv2.imencode(".png", np.zeros((4, 4), np.uint8))[1].tobytes()
    image = CompressedImage(**CompressedImage.stamp_fields(HEADER), format="png", data=png)
    with pytest.raises(ImageDecodeError, match="single-channel 16-bit millimetres, got shape \\(4, 4\\) uint8"):
        decode_depth_mm(image)
