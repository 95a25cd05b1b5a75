"""Camera images on the wire: the one place that encodes and decodes them.

The head camera publishes ``foxglove.CompressedImage`` messages (so recordings stay small and
Foxglove shows them): colour as JPEG, depth losslessly as a single-channel 16-bit PNG of
millimetres (0: no reading). Every consumer (ui, vision, tools reading recordings) turns a
message back into pixels through :func:`decode_rgb` and :func:`decode_depth_m`, which also
accept the ``foxglove.RawImage`` layouts (``rgb8`` / ``bgr8`` / ``mono8``; ``32FC1`` [m] /
``16UC1`` [mm]) so older recordings and test fixtures still decode.

Depth in millimetres is exact on the wire: what :func:`depth_to_mm` gives is what a reader gets
back (``decode_depth_mm``), bit for bit. Metres round to the nearest millimetre (at most 0.5 mm
off; the simulated Xtion's own quantisation steps are several millimetres at 1 m).
"""

from __future__ import annotations

import cv2
import numpy as np

from schemas.base import Header
from schemas.foxglove import CompressedImage, RawImage

DEFAULT_JPEG_QUALITY = 90
DEFAULT_PNG_LEVEL = 1
"""zlib level of depth PNGs. Measured on noisy 640x480 depth (benchmarks/frame_compression.py's
frames): without PNG's row filters, level 1 gives 178 KB in 6.4 ms, against 205 KB in 10.9 ms
with OpenCV's default adaptive filtering (the sensor's depth takes a few hundred distinct values,
which zlib finds repeated as they are; a filter's differences hide them); level 3, 159 KB in 13 ms."""
_PNG_NO_FILTER = [cv2.IMWRITE_PNG_FILTER, cv2.IMWRITE_PNG_FILTER_NONE] if hasattr(cv2, "IMWRITE_PNG_FILTER") else []
MAX_DEPTH_MM = 65535
"""The largest depth a 16-bit millimetre image holds (65.5 m); farther readings are clipped."""


class ImageDecodeError(ValueError):
    """An image message that does not hold what its key promises; the message says why."""


# -- encoding ------------------------------------------------------------------------------------
def encode_rgb_jpeg(rgb: np.ndarray, quality: int = DEFAULT_JPEG_QUALITY) -> bytes:
    """JPEG bytes of ``rgb``, shape (H, W, 3) uint8 RGB; ``quality`` 1-100."""
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise ValueError(f"colour image must be (H, W, 3) uint8, got {rgb.shape} {rgb.dtype}")
    if not 1 <= quality <= 100:
        raise ValueError(f"JPEG quality must be in 1..100, got {quality}")
    ok, data = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise ValueError("OpenCV could not encode the colour image as JPEG")
    return data.tobytes()


def depth_to_mm(depth_m: np.ndarray) -> np.ndarray:
    """(H, W) uint16 millimetres of metric depth ``depth_m`` (H, W) [m]: rounded to the nearest
    millimetre, no reading (0, NaN, infinite, negative) as 0, beyond 65.535 m clipped."""
    depth = np.asarray(depth_m, dtype=np.float32)
    if depth.ndim != 2:
        raise ValueError(f"depth image must be (H, W), got shape {depth.shape}")
    mm = depth * np.float32(1000.0)  # float32 throughout: ~3x faster than float64 on a frame
    np.rint(mm, out=mm)
    mm[~np.isfinite(mm) | (mm < 0)] = 0.0
    np.minimum(mm, MAX_DEPTH_MM, out=mm)
    return mm.astype(np.uint16)


def encode_depth_png(depth_mm: np.ndarray, level: int = DEFAULT_PNG_LEVEL) -> bytes:
    """16-bit single-channel PNG bytes of ``depth_mm`` (H, W) uint16 [mm]; zlib ``level`` 0-9."""
    if depth_mm.ndim != 2 or depth_mm.dtype != np.uint16:
        raise ValueError(f"depth image must be (H, W) uint16 millimetres, got {depth_mm.shape} {depth_mm.dtype}")
    ok, data = cv2.imencode(".png", depth_mm, [cv2.IMWRITE_PNG_COMPRESSION, level, *_PNG_NO_FILTER])
    if not ok:
        raise ValueError("OpenCV could not encode the depth image as PNG")
    return data.tobytes()


def compressed_rgb(header: Header, rgb: np.ndarray, quality: int = DEFAULT_JPEG_QUALITY) -> CompressedImage:
    """A ``foxglove.CompressedImage`` (JPEG) of ``rgb`` (H, W, 3) uint8, stamped by ``header``."""
    return CompressedImage(
        **CompressedImage.stamp_fields(header),
        format="jpeg",
        data=encode_rgb_jpeg(rgb, quality),
    )


def compressed_depth(header: Header, depth_m: np.ndarray, level: int = DEFAULT_PNG_LEVEL) -> CompressedImage:
    """A ``foxglove.CompressedImage`` (16-bit PNG [mm]) of ``depth_m`` (H, W) [m], stamped by ``header``."""
    return CompressedImage(
        **CompressedImage.stamp_fields(header),
        format="png",
        data=encode_depth_png(depth_to_mm(depth_m), level),
    )


# -- decoding ------------------------------------------------------------------------------------
def decode_rgb(image: CompressedImage | RawImage) -> np.ndarray:
    """(H, W, 3) uint8 RGB pixels of a colour image message (a new array)."""
    if isinstance(image, CompressedImage):
        pixels = _imdecode(image, cv2.IMREAD_COLOR)
        return cv2.cvtColor(pixels, cv2.COLOR_BGR2RGB)
    rows = np.frombuffer(image.data, dtype=np.uint8).reshape(image.height, image.step)
    if image.encoding == "rgb8":
        return rows[:, : image.width * 3].reshape(image.height, image.width, 3).copy()
    if image.encoding == "bgr8":
        return rows[:, : image.width * 3].reshape(image.height, image.width, 3)[:, :, ::-1].copy()
    if image.encoding == "mono8":
        return np.repeat(rows[:, : image.width, None], 3, axis=2)
    raise ImageDecodeError(f"colour image encoding {image.encoding!r} is not rgb8, bgr8 or mono8")


def decode_depth_mm(image: CompressedImage | RawImage) -> np.ndarray:
    """(H, W) uint16 millimetres of a ``png`` or ``16UC1`` depth image message, exactly as sent."""
    if isinstance(image, CompressedImage):
        if image.format != "png":
            raise ImageDecodeError(f"depth image must be a 16-bit PNG, got format {image.format!r}")
        pixels = _imdecode(image, cv2.IMREAD_UNCHANGED)
        if pixels.ndim != 2 or pixels.dtype != np.uint16:
            raise ImageDecodeError(
                f"depth PNG must be single-channel 16-bit millimetres, got shape {pixels.shape} {pixels.dtype}"
            )
        return pixels
    if image.encoding != "16UC1":
        raise ImageDecodeError(f"depth in millimetres needs encoding 16UC1, got {image.encoding!r}")
    rows = np.frombuffer(image.data, "<u2").reshape(image.height, image.step // 2)
    return rows[:, : image.width].astype(np.uint16)


def decode_depth_m(image: CompressedImage | RawImage) -> np.ndarray:
    """(H, W) float32 metric depth [m] (0: no reading) of a depth image message."""
    if isinstance(image, RawImage) and image.encoding == "32FC1":
        rows = np.frombuffer(image.data, "<f4").reshape(image.height, image.step // 4)
        return rows[:, : image.width].astype(np.float32)
    if isinstance(image, RawImage) and image.encoding != "16UC1":
        raise ImageDecodeError(f"depth image encoding must be 32FC1 [m] or 16UC1 [mm], got {image.encoding!r}")
    return decode_depth_mm(image).astype(np.float32) * np.float32(1e-3)


def _imdecode(image: CompressedImage, flags: int) -> np.ndarray:
    pixels = cv2.imdecode(np.frombuffer(image.data, dtype=np.uint8), flags)
    if pixels is None:
        raise ImageDecodeError(f"{len(image.data)} bytes do not decode as {image.format}")
    return pixels
