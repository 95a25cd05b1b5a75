"""From the wire to a usable RGB-D frame: images and calibration decoded and matched by stamp,
and the camera's odometry pose (``odom → base`` from ``sim/odom``, ``base → optical`` from
``sim/tf``) at the frame's stamp.

Every function returns the value or the *reason* it cannot (a string), so the service logs the
reason and skips the frame: a bad frame never raises and never yields a detection.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from schemas.base import Pose
from schemas.foxglove import CameraCalibration, CompressedImage, FrameTransforms, RawImage
from schemas.robot import Odometry
from services.image_codec import ImageDecodeError, decode_depth_m, decode_rgb
from services.sim.camera import Intrinsics
from services.vision.slam import se3

OPTICAL_FRAME = "head_camera_optical"
BASE_FRAME = "base"


@dataclass(frozen=True)
class RgbdFrame:
    """One camera frame: ``rgb`` (H, W, 3) uint8, ``depth`` (H, W) float32 [m] (0: no reading)."""

    stamp_ns: int
    rgb: np.ndarray
    depth: np.ndarray
    intrinsics: Intrinsics


def pose_matrix(pose: Pose) -> np.ndarray:
    """The (4, 4) transform of a wire ``Pose`` (position [m], quaternion ``[x, y, z, w]``)."""
    q = pose.orientation
    rotation = se3.quaternion_xyzw_to_rotation(np.array([q.x, q.y, q.z, q.w]))
    return se3.from_rotation_translation(rotation, np.array(pose.position.to_list()))


def intrinsics_from(info: CameraCalibration) -> Intrinsics | str:
    k = info.K
    if info.distortion_model not in ("plumb_bob", "") or any(abs(d) > 1e-12 for d in info.D):
        return f"camera calibration has lens distortion {info.D}; vision expects rectified images (D = 0)"
    if k[0] <= 0 or k[4] <= 0:
        return f"camera calibration unusable: fx, fy must be > 0, got {k[0]}, {k[4]}"
    return Intrinsics(info.width, info.height, k[0], k[4], k[2], k[5])


def rgb_from(image: CompressedImage | RawImage, intrinsics: Intrinsics) -> np.ndarray | str:
    """(H, W, 3) uint8 RGB of ``sim/camera/rgb`` (decoded by :mod:`services.image_codec`)."""
    try:
        rgb = decode_rgb(image)
    except ImageDecodeError as exc:
        return f"sim/camera/rgb: {exc}"
    if rgb.shape[:2] != (intrinsics.height, intrinsics.width):
        return (
            f"rgb image is {rgb.shape[1]}x{rgb.shape[0]} but the calibration is for "
            f"{intrinsics.width}x{intrinsics.height}"
        )
    return rgb


def depth_from(image: CompressedImage | RawImage, intrinsics: Intrinsics) -> np.ndarray | str:
    """(H, W) float32 depth [m] of ``sim/camera/depth`` (decoded by :mod:`services.image_codec`)."""
    try:
        depth = decode_depth_m(image)
    except ImageDecodeError as exc:
        return f"sim/camera/depth: {exc}"
    if depth.shape != (intrinsics.height, intrinsics.width):
        return (
            f"depth image is {depth.shape[1]}x{depth.shape[0]} but the calibration is for "
            f"{intrinsics.width}x{intrinsics.height}"
        )
    if not np.all(np.isfinite(depth)):
        return "depth image has NaN or infinite values (this camera reports no reading as 0)"
    if (depth < 0).any():
        return "depth image has negative values (expected metres, 0 for no reading)"
    if not (depth > 0).any():
        return "depth image has no reading at all (every pixel 0)"
    return depth


class FrameMatcher:
    """Collects ``sim/camera/{rgb,depth,info}`` and yields complete frames in stamp order.

    A frame is complete when all three parts with one stamp have arrived; a part older than the
    last frame handed out is refused as out of order; incomplete stamps older than a complete one
    are given up (reported as missing parts), and so are the oldest when more than
    ``max_pending`` stamps are waiting with nothing complete (no calibration at all, say)."""

    def __init__(self, max_pending: int = 8) -> None:
        self.max_pending = max_pending
        """Incomplete stamps kept at most (a camera that never sends calibration is reported)."""
        self._parts: dict[int, dict[str, object]] = {}
        self.last_stamp_ns = -1

    def add(self, part: str, message: CompressedImage | RawImage | CameraCalibration) -> str | None:
        """Store one part (``rgb``, ``depth`` or ``info``); returns a reason if it is refused."""
        stamp = message.header.stamp_ns
        if stamp <= self.last_stamp_ns:
            return (
                f"{part} frame at {stamp * 1e-9:.3f} s is out of order (already at {self.last_stamp_ns * 1e-9:.3f} s)"
            )
        if message.header.frame_id != OPTICAL_FRAME:
            return f"{part} frame is in {message.header.frame_id!r}, expected {OPTICAL_FRAME!r}"
        self._parts.setdefault(stamp, {})[part] = message
        return None

    def complete(self) -> tuple[list[tuple[int, dict[str, object]]], list[str]]:
        """Complete frames in stamp order, and reasons for the stamps given up."""
        done = sorted(s for s, parts in self._parts.items() if len(parts) == 3)
        if not done:
            reasons = []
            while len(self._parts) > self.max_pending:
                stamp = min(self._parts)
                missing = sorted({"rgb", "depth", "info"} - set(self._parts.pop(stamp)))
                reasons.append(f"frame at {stamp * 1e-9:.3f} s never completed (missing {', '.join(missing)})")
            return [], reasons
        newest = done[-1]
        frames, reasons = [], []
        for stamp in sorted(self._parts):
            if stamp > newest:
                break
            parts = self._parts.pop(stamp)
            if len(parts) == 3:
                frames.append((stamp, parts))
            else:
                missing = sorted({"rgb", "depth", "info"} - set(parts))
                reasons.append(f"frame at {stamp * 1e-9:.3f} s never completed (missing {', '.join(missing)})")
        self.last_stamp_ns = newest
        return frames, reasons


def decode_frame(stamp_ns: int, parts: dict[str, object]) -> RgbdFrame | str:
    info, rgb_msg, depth_msg = parts["info"], parts["rgb"], parts["depth"]
    images = CompressedImage | RawImage
    assert isinstance(info, CameraCalibration) and isinstance(rgb_msg, images) and isinstance(depth_msg, images)
    intrinsics = intrinsics_from(info)
    if isinstance(intrinsics, str):
        return intrinsics
    rgb = rgb_from(rgb_msg, intrinsics)
    if isinstance(rgb, str):
        return rgb
    depth = depth_from(depth_msg, intrinsics)
    if isinstance(depth, str):
        return depth
    return RgbdFrame(stamp_ns, rgb, depth, intrinsics)


class CameraOdometry:
    """``odom → head_camera_optical`` at a stamp, from ``sim/odom`` and ``sim/tf`` (50 Hz each),
    each interpolated on SE(3) between the samples either side of the stamp (the newest one at
    or before it if none after has come yet). Interpolation matters: a 20 ms old sample while the
    base turns at 0.15 rad/s is 3 mrad off, more than the visual odometry's own error.

    Samples either side may be up to ``max_gap_ns`` apart (250 ms): on loaded cores the bus
    drops some 50 Hz samples (measured beside the sim and the camera at load ~32: half of
    vision's frames were skipped for want of a sample within 50 ms before them), and between
    two samples of a smooth motion the interpolation still holds. Without a sample after the
    stamp, the one before must be at most ``max_age_ns`` old (50 ms: no extrapolation)."""

    def __init__(self, max_age_ns: int = 50_000_000, keep: int = 64, max_gap_ns: int = 250_000_000) -> None:
        self.max_age_ns = max_age_ns
        self.max_gap_ns = max_gap_ns
        self.keep = keep
        self._odom: list[tuple[int, np.ndarray]] = []
        self._camera: list[tuple[int, np.ndarray]] = []

    def add_odometry(self, message: Odometry) -> None:
        self._odom = ([*self._odom, (message.header.stamp_ns, pose_matrix(message.pose))])[-self.keep :]

    def add_transforms(self, message: FrameTransforms) -> None:
        for t in message.transforms:
            if t.parent_frame_id == BASE_FRAME and t.child_frame_id == OPTICAL_FRAME:
                rotation = se3.quaternion_xyzw_to_rotation(np.array(t.rotation.to_list()))
                pose = se3.from_rotation_translation(rotation, np.array(t.translation.to_list()))
                self._camera = ([*self._camera, (t.timestamp.to_ns(), pose)])[-self.keep :]

    def at(self, stamp_ns: int) -> np.ndarray | str:
        odom = _at_or_before(self._odom, stamp_ns, self.max_age_ns, self.max_gap_ns)
        camera = _at_or_before(self._camera, stamp_ns, self.max_age_ns, self.max_gap_ns)
        if odom is None:
            return f"no sim/odom within {self.max_age_ns * 1e-6:.0f} ms before the frame at {stamp_ns * 1e-9:.3f} s"
        if camera is None:
            return (
                f"no sim/tf base -> {OPTICAL_FRAME} within {self.max_age_ns * 1e-6:.0f} ms "
                f"before the frame at {stamp_ns * 1e-9:.3f} s"
            )
        return odom @ camera

    def caught_up(self, stamp_ns: int) -> bool:
        """Whether both streams have a sample at or after ``stamp_ns`` (else a frame at that
        stamp can wait for them: on loaded cores they may arrive after the camera's frame)."""
        return bool(self._odom and self._camera) and min(self._odom[-1][0], self._camera[-1][0]) >= stamp_ns

    def base_from_camera(self, stamp_ns: int) -> np.ndarray | None:
        return _at_or_before(self._camera, stamp_ns, self.max_age_ns, self.max_gap_ns)


def _at_or_before(
    items: list[tuple[int, np.ndarray]], stamp_ns: int, max_age_ns: int, max_gap_ns: int | None = None
) -> np.ndarray | None:
    """The pose at ``stamp_ns``: interpolated between the nearest samples around it if they are
    at most ``max_gap_ns`` apart (default ``max_age_ns``), else the newest one before it if that
    is at most ``max_age_ns`` older; ``None`` otherwise."""
    gap = max_age_ns if max_gap_ns is None else max_gap_ns
    before = after = None
    for stamp, pose in items:
        if stamp <= stamp_ns:
            before = (stamp, pose)
        elif after is None:
            after = (stamp, pose)
    if before is None:
        return None
    if before[0] == stamp_ns:
        return before[1]
    if after is not None and after[0] - before[0] <= gap:
        fraction = (stamp_ns - before[0]) / (after[0] - before[0])
        return before[1] @ se3.exp(fraction * se3.log(se3.inverse(before[1]) @ after[1]))
    return before[1] if stamp_ns - before[0] <= max_age_ns else None
