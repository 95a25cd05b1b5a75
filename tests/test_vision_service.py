"""The vision service's node on the in-process bus: frames matched by stamp, detections with
their map pose, the camera pose, the memory that outlives the view, and bad frames skipped with
a reason and no detection."""

from __future__ import annotations

import logging

import cv2
import numpy as np
import pytest

from schemas.base import Header, Time
from schemas.foxglove import CameraCalibration, CompressedImage, FrameTransform, FrameTransforms
from schemas.robot import Odometry
from schemas.vision import Detections, MemorisedObjects
from services.image_codec import compressed_depth, compressed_rgb
from services.memory_bus import MemoryBus
from services.vision.config import VisionConfig
from services.vision.frame_inputs import pose_matrix
from services.vision.main import VisionNode, wire_pose
from services.vision.slam import se3
from tests.vision_synthetic import INTRINSICS, marker_pose, render_marker

PERIOD_NS = 66_666_667
# the camera 1.2 m up, looking along the base's x axis (optical z = base x, optical x = −base y)
BASE_FROM_CAMERA = se3.from_rotation_translation(
    np.array([[0, 0, 1.0], [-1, 0, 0], [0, -1, 0]]), np.array([0.1, 0, 1.2])
)
ODOM_FROM_BASE = se3.from_rotation_translation(
    se3.exp(np.array([0, 0, 0, 0, 0, 0.4]))[:3, :3], np.array([0.5, -0.2, 0])
)


class Camera:
    """Publishes what the sim and the camera would, on a memory bus."""

    def __init__(self, bus: MemoryBus) -> None:
        self.pub = {name: bus.publisher(name) for name in ("sim/camera/rgb", "sim/camera/depth", "sim/camera/info")}
        self.tf = bus.publisher("sim/tf")
        self.odom = bus.publisher("sim/odom")

    def frame(
        self,
        stamp: int,
        rgb: np.ndarray,
        depth: np.ndarray,
        rgb_payload: tuple[str, bytes] | None = None,
        depth_payload: tuple[str, bytes] | None = None,
        info: bool = True,
    ) -> None:
        self.tf.publish(
            FrameTransforms(
                header=self.tf.header(stamp),
                transforms=[
                    FrameTransform(
                        timestamp=Time.from_ns(stamp),
                        parent_frame_id="base",
                        child_frame_id="head_camera_optical",
                        translation=wire_pose(BASE_FROM_CAMERA).position,
                        rotation=wire_pose(BASE_FROM_CAMERA).orientation,
                    )
                ],
            )
        )
        self.odom.publish(
            Odometry(
                header=self.odom.header(stamp, "odom"), pose=wire_pose(ODOM_FROM_BASE), linear_mps=0, angular_radps=0
            )
        )
        spoilt = {"rgb": rgb_payload, "depth": depth_payload}
        for part, image in (("rgb", rgb), ("depth", depth)):
            pub = self.pub[f"sim/camera/{part}"]
            header = pub.header(stamp, "head_camera_optical")
            payload = spoilt[part]
            if payload is None:  # what the camera publishes (services.image_codec)
                pub.publish(compressed_rgb(header, image) if part == "rgb" else compressed_depth(header, image))
            else:
                pub.publish(CompressedImage(**CompressedImage.stamp_fields(header), format=payload[0], data=payload[1]))  # type: ignore[arg-type]
        if info:
            pub = self.pub["sim/camera/info"]
            header = pub.header(stamp, "head_camera_optical")
            k = INTRINSICS
            pub.publish(
                CameraCalibration(
                    **CameraCalibration.stamp_fields(header),
                    width=k.width,
                    height=k.height,
                    K=[k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1],
                    P=[k.fx, 0, k.cx, 0, 0, k.fy, k.cy, 0, 0, 0, 1, 0],
                )
            )


@pytest.fixture
def rig() -> tuple[MemoryBus, Camera, VisionNode, list[Detections], list[MemorisedObjects]]:
    bus = MemoryBus()
    detections: list[Detections] = []
    objects: list[MemorisedObjects] = []
    bus.subscribe("vision/detections", callback=lambda r: detections.append(r.message))  # type: ignore[arg-type]
    bus.subscribe("vision/objects", callback=lambda r: objects.append(r.message))  # type: ignore[arg-type]
    node = VisionNode(bus, VisionConfig(detectors="marker"))
    return bus, Camera(bus), node, detections, objects


def test_marker_frames_give_detections_with_map_pose_and_a_memory_that_outlives_the_view(rig) -> None:  # type: ignore[no-untyped-def]
    _bus, camera, node, detections, objects = rig
    rotation, position = marker_pose(1.0, (10.0, -15.0, 5.0))
    rgb, depth = render_marker(rotation, position)
    for i in range(1, 4):
        camera.frame(i * PERIOD_NS, rgb, depth)
    assert node.step() == 3
    assert [d.header.stamp_ns for d in detections] == [PERIOD_NS, 2 * PERIOD_NS, 3 * PERIOD_NS]
    head = next(d for d in detections[-1].detections if d.object_id == "user_head")
    assert head.covariance is not None and head.map_pose is not None
    expected = ODOM_FROM_BASE @ BASE_FROM_CAMERA @ pose_matrix(head.pose)
    assert np.linalg.norm(pose_matrix(head.map_pose)[:3, 3] - expected[:3, 3]) < 0.005
    marker = next(d for d in detections[-1].detections if d.object_id == "marker_7")
    assert np.linalg.norm(pose_matrix(marker.pose)[:3, 3] - position) < 0.005
    # the marker leaves the view: no detection, the memory keeps it where it was
    empty_rgb = np.full_like(rgb, 110)
    for i in range(4, 7):
        camera.frame(i * PERIOD_NS, empty_rgb, depth)
    assert node.step() == 3
    assert detections[-1].detections == []
    remembered = {o.object_id: o for o in objects[-1].objects}
    assert set(remembered) == {"marker_7", "user_head"}
    kept = remembered["user_head"]
    assert not kept.in_view and kept.last_seen.to_ns() == 3 * PERIOD_NS and kept.sightings == 3
    assert np.linalg.norm(pose_matrix(kept.pose)[:3, 3] - expected[:3, 3]) < 0.005
    assert objects[-1].header.frame_id == "map"


@pytest.mark.parametrize(
    ("spoil", "reason"),
    [
        ("size", "but the calibration is for 640x480"),
        ("garbage", "sim/camera/rgb: 6 bytes do not decode as jpeg"),
        ("depth_8bit", "depth PNG must be single-channel 16-bit millimetres"),
        ("zeros", "no reading at all"),
        ("depth_format", "depth image must be a 16-bit PNG, got format 'jpeg'"),
        ("no_info", "never completed (missing info)"),
        ("out_of_order", "out of order"),
    ],
)
def test_bad_frames_are_skipped_with_a_reason_and_give_no_detection(rig, caplog, spoil: str, reason: str) -> None:  # type: ignore[no-untyped-def]
    _bus, camera, node, detections, _ = rig
    rotation, position = marker_pose(1.0, (0.0, 0.0, 0.0))
    rgb, depth = render_marker(rotation, position)
    camera.frame(2 * PERIOD_NS, rgb, depth)
    node.step()
    bad = 3 * PERIOD_NS
    with caplog.at_level(logging.WARNING, logger="surrogate.vision"):
        if spoil == "size":
            camera.frame(bad, rgb[:240, :320].copy(), depth[:240, :320].copy())
        elif spoil == "garbage":
            camera.frame(bad, rgb, depth, rgb_payload=("jpeg", b"\xff\xd8oops"))
        elif spoil == "depth_8bit":
            camera.frame(bad, rgb, depth, depth_payload=("png", cv2.imencode(".png", rgb[..., 0])[1].tobytes()))
        elif spoil == "zeros":
            camera.frame(bad, rgb, np.zeros_like(depth))
        elif spoil == "depth_format":
            camera.frame(bad, rgb, depth, depth_payload=("jpeg", cv2.imencode(".jpg", rgb)[1].tobytes()))
        elif spoil == "no_info":
            camera.frame(bad, rgb, depth, info=False)
        elif spoil == "out_of_order":
            camera.frame(PERIOD_NS, rgb, depth)
        camera.frame(4 * PERIOD_NS, rgb, depth)  # a good frame after it
        node.step()
    stamps = [d.header.stamp_ns for d in detections]
    assert bad not in stamps and PERIOD_NS not in stamps[1:]
    assert stamps[-1] == 4 * PERIOD_NS and detections[-1].detections  # the service goes on
    assert any(reason in r.getMessage() for r in caplog.records), [r.getMessage() for r in caplog.records]


def test_unknown_detector_names_the_known_ones() -> None:
    with pytest.raises(ValueError, match=r"unknown detector\(s\) \['cann'\]; known: \['can', 'forearm', 'marker'\]"):
        VisionNode(MemoryBus(), VisionConfig(detectors="marker,cann"))


def test_detections_keep_their_covariance_symmetric_and_in_metres() -> None:
    bus = MemoryBus()
    got: list[Detections] = []
    bus.subscribe("vision/detections", callback=lambda r: got.append(r.message))  # type: ignore[arg-type]
    node = VisionNode(bus, VisionConfig(slam=False, detectors="marker"))
    rotation, position = marker_pose(1.2, (0.0, 20.0, 0.0))
    Camera(bus).frame(PERIOD_NS, *render_marker(rotation, position))
    node.step()
    marker = next(d for d in got[-1].detections if d.object_id == "marker_7")
    assert marker.covariance is not None
    cov = np.array(marker.covariance).reshape(6, 6)
    np.testing.assert_allclose(cov, cov.T)
    assert 0 < np.sqrt(cov[2, 2]) < 0.01  # depth-refined range: millimetres, not metres


def test_camera_odometry_is_interpolated_to_the_frame_stamp() -> None:
    from services.vision.frame_inputs import CameraOdometry

    def odometry(stamp: int, x: float, yaw: float) -> Odometry:
        pose = wire_pose(
            se3.from_rotation_translation(se3.exp(np.array([0, 0, 0, 0, 0, yaw]))[:3, :3], np.array([x, 0, 0]))
        )
        return Odometry(header=Header(stamp_ns=stamp, frame_id="odom"), pose=pose, linear_mps=0, angular_radps=0)

    poses = CameraOdometry()
    transforms = FrameTransforms(
        header=Header(stamp_ns=0),
        transforms=[
            FrameTransform(
                timestamp=Time.from_ns(t),
                parent_frame_id="base",
                child_frame_id="head_camera_optical",
                translation=wire_pose(BASE_FROM_CAMERA).position,
                rotation=wire_pose(BASE_FROM_CAMERA).orientation,
            )
            for t in (0, 20_000_000)
        ],
    )
    poses.add_transforms(transforms)
    poses.add_odometry(odometry(0, 0.0, 0.0))
    assert isinstance(poses.at(5_000_000), np.ndarray)  # only a sample before: that one
    poses.add_odometry(odometry(20_000_000, 0.002, 0.004))
    middle = poses.at(5_000_000)
    assert isinstance(middle, np.ndarray)
    base = middle @ se3.inverse(BASE_FROM_CAMERA)
    np.testing.assert_allclose(se3.log(base)[5], 0.001, atol=1e-9)
    np.testing.assert_allclose(base[0, 3], 0.0005, atol=1e-6)
    assert "no sim/odom within 50 ms" in str(poses.at(200_000_000))
    # samples lost on the bus: across a 200 ms gap the two either side are still interpolated
    poses.add_odometry(odometry(220_000_000, 0.022, 0.044))
    poses.add_transforms(
        transforms.model_copy(
            update={
                "transforms": [
                    t.model_copy(update={"timestamp": Time.from_ns(220_000_000)}) for t in transforms.transforms[:1]
                ]
            }
        )
    )
    across = poses.at(120_000_000)
    assert isinstance(across, np.ndarray)
    base = across @ se3.inverse(BASE_FROM_CAMERA)
    np.testing.assert_allclose(se3.log(base)[5], 0.024, atol=1e-9)
    np.testing.assert_allclose(base[0, 3], 0.012, atol=1e-4)
    assert "no sim/odom within 50 ms" in str(poses.at(300_000_000))  # none after: no extrapolation


def test_a_camera_without_calibration_is_reported_and_nothing_piles_up(rig, caplog) -> None:  # type: ignore[no-untyped-def]
    _bus, camera, node, detections, _ = rig
    rgb, depth = render_marker(*marker_pose(1.0, (0.0, 0.0, 0.0)))
    with caplog.at_level(logging.WARNING, logger="surrogate.vision"):
        for i in range(1, 13):
            camera.frame(i * PERIOD_NS, rgb, depth, info=False)
            node.step()
    assert detections == []
    assert len(node.matcher._parts) <= node.matcher.max_pending
    assert any("never completed (missing info)" in r.getMessage() for r in caplog.records)


def test_a_frame_waits_for_odometry_that_comes_after_it(rig, caplog) -> None:  # type: ignore[no-untyped-def]
    """On loaded cores ``sim/odom`` can arrive after the camera's frame: the frame is held (not
    skipped) and processed once a sample at or after its stamp has come; one whose odometry never
    comes is processed after a few newer frames with what there is, here skipped with the reason."""
    _bus, camera, node, detections, _objects = rig
    rgb, depth = render_marker(*marker_pose(1.0, (10.0, -15.0, 5.0)))
    camera.frame(PERIOD_NS, rgb, depth)
    assert node.step() == 1
    odom_publish, tf_publish = camera.odom.publish, camera.tf.publish
    camera.odom.publish = camera.tf.publish = lambda message: None  # type: ignore[method-assign]
    camera.frame(2 * PERIOD_NS, rgb, depth)
    assert node.step() == 0 and len(node.waiting) == 1  # held, not skipped
    camera.odom.publish, camera.tf.publish = odom_publish, tf_publish  # type: ignore[method-assign]
    camera.frame(3 * PERIOD_NS, rgb, depth)
    assert node.step() == 2  # the held one (odometry interpolated) and the new one
    assert [d.header.stamp_ns for d in detections] == [PERIOD_NS, 2 * PERIOD_NS, 3 * PERIOD_NS]
    assert not node.skipped
    # odometry that never comes: 4 frames wait, the 5th pushes the oldest through, skipped
    camera.odom.publish = camera.tf.publish = lambda message: None  # type: ignore[method-assign]
    with caplog.at_level(logging.WARNING, logger="surrogate.vision"):
        for i in range(4, 9):
            camera.frame(i * PERIOD_NS + 300_000_000, rgb, depth)
            assert node.step() == 0
    assert len(node.waiting) == 4
    assert node.skipped["no sim/odom within 50 ms before the frame"] == 1
    assert "no sim/odom within 50 ms" in caplog.text
