"""Heavy detectors (the can, the forearm) on the vision service's worker threads: results taken a
fixed number of frames later in lockstep, carried into every later frame through the camera's map
pose with ``measured_at``, memorised at the stamp they were measured at; a failing one does not
stop the service; the forearm's context holds the HMD marker's pose, seen or remembered."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from schemas.base import Pose, Quaternion, Vector3
from schemas.vision import Detection, Detections, MemorisedObjects
from services.memory_bus import MemoryBus
from services.sim.camera import Intrinsics
from services.vision.carried import Measurement, carried_box, carry
from services.vision.config import VisionConfig
from services.vision.detectors import FrameContext
from services.vision.frame_inputs import pose_matrix
from services.vision.main import VisionNode, wire_pose
from services.vision.slam import se3
from tests.test_vision_service import BASE_FROM_CAMERA, ODOM_FROM_BASE, PERIOD_NS, Camera
from tests.vision_synthetic import INTRINSICS, marker_pose, render_marker

CAN_IN_CAMERA = se3.from_rotation_translation(np.eye(3), np.array([0.1, 0.05, 0.9]))


class FakeCan:
    """A heavy detector that finds the can at :data:`CAN_IN_CAMERA` and records what it was given."""

    def __init__(self, fail: bool = False) -> None:
        self.fail = fail
        self.contexts: list[FrameContext] = []
        self.calls = 0

    def __call__(
        self, rgb: np.ndarray, depth: np.ndarray, intrinsics: Intrinsics, context: FrameContext
    ) -> list[Detection]:
        self.calls += 1
        self.contexts.append(context)
        if self.fail:
            raise RuntimeError("the can detector broke")
        covariance = np.diag([1e-6] * 3 + [1e-4] * 3)
        return [
            Detection(
                object_id="can",
                kind="object",
                detector="textured",
                pose=wire_pose(CAN_IN_CAMERA),
                confidence=0.9,
                bbox=[300.0, 200.0, 40.0, 60.0],
                covariance=[float(v) for v in covariance.reshape(-1)],
            )
        ]


def _node(heavy: FakeCan, latency: int = 3) -> tuple[VisionNode, Camera, list[Detections], list[MemorisedObjects]]:
    bus = MemoryBus()
    got: list[Detections] = []
    objects: list[MemorisedObjects] = []
    bus.subscribe("vision/detections", callback=lambda r: got.append(r.message))  # type: ignore[arg-type]
    bus.subscribe("vision/objects", callback=lambda r: objects.append(r.message))  # type: ignore[arg-type]
    cfg = VisionConfig(detectors="marker", slam=False, heavy_latency_frames=latency)
    node = VisionNode(bus, cfg, heavy_detectors=[("can", heavy)])
    return node, Camera(bus), got, objects


@pytest.fixture(scope="module")
def marker_frame() -> tuple[np.ndarray, np.ndarray]:
    rotation, position = marker_pose(1.0, (0.0, 10.0, 0.0))
    return render_marker(rotation, position)


def test_in_lockstep_a_heavy_result_comes_a_fixed_number_of_frames_later_and_is_carried(marker_frame) -> None:  # type: ignore[no-untyped-def]
    heavy = FakeCan()
    node, camera, got, objects = _node(heavy, latency=3)
    try:
        for i in range(1, 9):
            camera.frame(i * PERIOD_NS, *marker_frame)
            assert node.step(lockstep=True) == 1
    finally:
        node.close()
    cans = [[d for d in message.detections if d.object_id == "can"] for message in got]
    assert [len(c) for c in cans] == [0, 0, 0, 1, 1, 1, 1, 1]
    measured = [c[0].measured_at.to_ns() if c and c[0].measured_at else None for c in cans]
    # frame 1 submitted, taken at frame 4; frame 4 submitted, taken at frame 7
    assert measured == [None, None, None, PERIOD_NS, PERIOD_NS, PERIOD_NS, 4 * PERIOD_NS, 4 * PERIOD_NS]
    assert heavy.calls == 3  # frames 1, 4, 7: the frames between were not queued for it
    can = cans[-1][0]
    np.testing.assert_allclose(pose_matrix(can.pose), CAN_IN_CAMERA, atol=1e-9)  # the camera did not move
    assert can.bbox == pytest.approx([300.0, 200.0, 40.0, 60.0])
    assert can.map_pose is not None
    expected_map = ODOM_FROM_BASE @ BASE_FROM_CAMERA @ CAN_IN_CAMERA
    np.testing.assert_allclose(pose_matrix(can.map_pose), expected_map, atol=1e-9)
    remembered = {o.object_id: o for o in objects[-1].objects}
    assert remembered["can"].last_seen.to_ns() == 4 * PERIOD_NS and remembered["can"].sightings == 2
    assert {"marker_7", "user_head"} <= set(remembered)  # the light detector ran on every frame


def test_a_carried_result_is_dropped_after_carry_s(marker_frame) -> None:  # type: ignore[no-untyped-def]
    heavy = FakeCan()
    bus = MemoryBus()
    got: list[Detections] = []
    bus.subscribe("vision/detections", callback=lambda r: got.append(r.message))  # type: ignore[arg-type]
    cfg = VisionConfig(detectors="marker", slam=False, heavy_latency_frames=1, carry_s=0.1)
    node = VisionNode(bus, cfg, heavy_detectors=[("can", heavy)])
    camera = Camera(bus)
    try:
        for i in range(1, 5):
            camera.frame(i * PERIOD_NS, *marker_frame)
            node.step(lockstep=True)
    finally:
        node.close()
    # frame 2 takes frame 1's result (67 ms old); frame 3 takes frame 2's; never older than 0.1 s
    ages = [
        [
            (message.header.stamp_ns - (d.measured_at.to_ns() if d.measured_at else 0))
            for d in message.detections
            if d.object_id == "can"
        ]
        for message in got
    ]
    assert ages[0] == [] and all(a == [PERIOD_NS] for a in ages[1:])


def test_a_failing_heavy_detector_does_not_stop_the_service(marker_frame) -> None:  # type: ignore[no-untyped-def]
    heavy = FakeCan(fail=True)
    node, camera, got, _ = _node(heavy, latency=1)
    try:
        for i in range(1, 5):
            camera.frame(i * PERIOD_NS, *marker_frame)
            assert node.step(lockstep=True) == 1
    finally:
        node.close()
    assert len(got) == 4 and all(any(d.object_id == "user_head" for d in m.detections) for m in got)
    assert not any(d.object_id == "can" for m in got for d in m.detections)
    assert node.heavy.failures >= 2


def test_the_heavy_context_has_the_hmd_marker_seen_or_remembered(marker_frame) -> None:  # type: ignore[no-untyped-def]
    heavy = FakeCan()
    node, camera, got, _ = _node(heavy, latency=1)
    rgb, depth = marker_frame
    try:
        camera.frame(PERIOD_NS, rgb, depth)
        node.step(lockstep=True)
        for i in (2, 3):
            camera.frame(i * PERIOD_NS, np.full_like(rgb, 110), depth)  # the marker leaves the view
            node.step(lockstep=True)  # frame 3 takes frame 2's result
    finally:
        node.close()
    seen = next(d for d in got[0].detections if d.object_id == "marker_7")
    assert len(heavy.contexts) >= 2
    for context in heavy.contexts[:2]:
        assert context.hmd_marker_in_camera is not None
        np.testing.assert_allclose(context.hmd_marker_in_camera, pose_matrix(seen.pose), atol=1e-6)
    assert not any(d.object_id == "marker_7" for d in got[1].detections)


def test_in_real_time_results_are_taken_when_they_are_done(marker_frame) -> None:  # type: ignore[no-untyped-def]
    release = threading.Event()

    class Slow(FakeCan):
        def __call__(self, rgb, depth, intrinsics, context):  # type: ignore[no-untyped-def]
            release.wait(10.0)
            return super().__call__(rgb, depth, intrinsics, context)

    heavy = Slow()
    node, camera, got, _ = _node(heavy)
    try:
        for i in range(1, 4):
            camera.frame(i * PERIOD_NS, *marker_frame)
            node.step(lockstep=False)  # never waits for the worker
        release.set()
        worker = node.heavy.workers[0]
        for _ in range(200):
            if worker.jobs_done:
                break
            threading.Event().wait(0.01)
        camera.frame(4 * PERIOD_NS, *marker_frame)
        node.step(lockstep=False)
        pending = worker.pending
    finally:
        node.close()
    assert [any(d.object_id == "can" for d in m.detections) for m in got] == [False, False, False, True]
    assert heavy.contexts[0].stamp_ns == PERIOD_NS  # frames 2 and 3 came while it worked: not queued
    assert pending is not None and pending.frame.stamp_ns == 4 * PERIOD_NS  # frame 4 once it was free


def test_carry_turns_the_measurement_into_the_new_camera_frame() -> None:
    k = INTRINSICS
    map_from_camera_then = se3.exp(np.array([0.2, -0.1, 0.0, 0.0, 0.0, 0.3]))
    map_from_camera_now = se3.exp(np.array([0.25, -0.05, 0.0, 0.0, 0.02, 0.35]))
    camera_from_object = se3.from_rotation_translation(np.eye(3), np.array([0.05, 0.02, 1.0]))
    map_from_object = map_from_camera_then @ camera_from_object
    detection = FakeCan()(np.zeros(1), np.zeros(1), k, FrameContext())[0].model_copy(
        update={"pose": wire_pose(camera_from_object)}
    )
    covariance = np.diag([1e-6, 4e-6, 9e-6, 1e-4, 1e-4, 1e-4])
    carried = carry(Measurement(detection, map_from_object, covariance, 5), map_from_camera_now, 9, k, wire_pose)
    expected = se3.inverse(map_from_camera_now) @ map_from_object
    np.testing.assert_allclose(pose_matrix(carried.pose), expected, atol=1e-9)
    assert carried.measured_at is not None and carried.measured_at.to_ns() == 5
    cov = np.array(carried.covariance).reshape(6, 6)
    np.testing.assert_allclose(np.linalg.eigvalsh(cov[:3, :3]), [1e-6, 4e-6, 9e-6], rtol=1e-9)  # turned, not changed
    # the box follows the centre's image
    now = expected[:3, 3]
    x, y, w, h = carried.bbox
    scale = 1.0 / now[2]  # the depth then over the depth now
    u, v = k.fx * now[0] / now[2] + k.cx, k.fy * now[1] / now[2] + k.cy
    was_u, was_v = k.fx * 0.05 + k.cx, k.fy * 0.02 + k.cy
    assert x + w / 2 == pytest.approx(u + (320.0 - was_u) * scale, rel=1e-6)
    assert y + h / 2 == pytest.approx(v + (230.0 - was_v) * scale, rel=1e-6)
    assert (w, h) == pytest.approx((40.0 * scale, 60.0 * scale))


def test_a_box_behind_the_camera_is_dropped() -> None:
    assert carried_box([1.0, 2.0, 3.0, 4.0], np.array([0, 0, 1.0]), np.array([0, 0, -0.5]), INTRINSICS) == []


def test_wire_pose_round_trip_of_a_detection() -> None:
    pose = Pose(position=Vector3(x=0.1, y=0.2, z=0.3), orientation=Quaternion(x=0, y=0, z=0, w=1))
    np.testing.assert_allclose(pose_matrix(wire_pose(pose_matrix(pose))), pose_matrix(pose))
