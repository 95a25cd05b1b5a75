"""The robot camera image as the view's background: a camera image message to an RGB array."""

from __future__ import annotations

import numpy as np

from schemas.foxglove import CompressedImage, RawImage
from services.image_codec import ImageDecodeError, decode_rgb


class CameraImageError(ValueError):
    """A camera image the view cannot draw on (unsupported encoding, undecodable bytes)."""


def rgb_from_image(image: CompressedImage | RawImage) -> np.ndarray:
    """``(height, width, 3)`` uint8 RGB (a copy) from ``sim/camera/rgb``: a JPEG / PNG
    ``CompressedImage`` or an ``rgb8`` / ``bgr8`` / ``mono8`` ``RawImage``."""
    try:
        return decode_rgb(image)
    except ImageDecodeError as exc:
        raise CameraImageError(f"{exc}: it cannot be shown in the view") from exc


rgb_from_raw = rgb_from_image
"""The former name, for callers that pass a ``RawImage``."""


def plain_background(width: int, height: int, grey_level: int = 48) -> np.ndarray:
    """A uniform dark grey ``(height, width, 3)`` RGB image, used when no camera image is available."""
    return np.full((height, width, 3), grey_level, dtype=np.uint8)
