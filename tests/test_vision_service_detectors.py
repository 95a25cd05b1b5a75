"""The real can and forearm detectors in the vision service (in-process bus, rendered frames
through the camera noise model): each publishes a detection near the truth with its covariance,
image box and map pose, and is memorised. Slow: the can model and the forearm template are built
on first use if missing (``out/``, ~15 s and ~2 s), and a forearm registration takes ~1 s."""

from __future__ import annotations

import numpy as np
import pytest

from schemas.vision import Detections, MemorisedObjects
from services.camera.noise import apply_camera_noise
from services.camera.noise_config import CameraNoiseConfig
from services.memory_bus import MemoryBus
from services.vision.config import VisionConfig
from services.vision.frame_inputs import pose_matrix
from services.vision.main import VisionNode
from tests.test_vision_service import PERIOD_NS, Camera

pytestmark = pytest.mark.slow


def _run(
    detectors: str, frames: list[tuple[np.ndarray, np.ndarray]]
) -> tuple[list[Detections], list[MemorisedObjects]]:
    bus = MemoryBus()
    got: list[Detections] = []
    objects: list[MemorisedObjects] = []
    bus.subscribe("vision/detections", callback=lambda r: got.append(r.message))  # type: ignore[arg-type]
    bus.subscribe("vision/objects", callback=lambda r: objects.append(r.message))  # type: ignore[arg-type]
    node = VisionNode(bus, VisionConfig(detectors=detectors, slam=False, heavy_latency_frames=1))
    camera = Camera(bus)
    try:
        for i, (rgb, depth) in enumerate(frames, start=1):
            camera.frame(i * PERIOD_NS, rgb, depth)
            assert node.step(lockstep=True) == 1
    finally:
        node.close()
    return got, objects


def _inside(box: list[float], pixel: np.ndarray) -> bool:
    x, y, w, h = box
    return x <= pixel[0] <= x + w and y <= pixel[1] <= y + h


def test_the_can_is_published_near_the_truth_with_its_box_and_memorised() -> None:
    from services.vision.textured.eval_scene import EvaluationRig, seeded_can_views, stage_can_view

    rig = EvaluationRig(noise=CameraNoiseConfig(seed=3))
    try:
        stage_can_view(rig, seeded_can_views(1, 3, distance_m=(0.8, 0.8))[0])
        frames = [rig.render() for _ in range(3)]
        truth = rig.truth().position
        k = rig.intrinsics
    finally:
        rig.close()
    got, objects = _run("can", frames)
    cans = [d for d in got[-1].detections if d.object_id == "can"]
    assert len(cans) == 1, [m.detections for m in got]
    can = cans[0]
    assert can.kind == "object" and can.detector == "textured" and can.covariance is not None
    assert can.measured_at is not None and can.measured_at.to_ns() == 2 * PERIOD_NS
    assert np.linalg.norm(pose_matrix(can.pose)[:3, 3] - truth) < 0.01
    pixel = np.array([k.fx * truth[0] / truth[2] + k.cx, k.fy * truth[1] / truth[2] + k.cy])
    assert _inside(can.bbox, pixel) and can.map_pose is not None
    assert "can" in {o.object_id for o in objects[-1].objects}


def test_the_forearm_is_registered_in_the_box_placed_from_the_hmd_marker() -> None:
    from services.vision.forearm.views import ForearmScene, view_forearm_from

    scene = ForearmScene()
    try:
        view_forearm_from(scene, 1.0, 0.0, np.array([320.0, 360.0]))
        assert scene.marker_visible()
        k = scene.intrinsics.matrix()
        frames = []
        for i in range(3):
            view = scene.render()
            frames.append(apply_camera_noise(view.rgb, view.depth, k, (i + 1) * PERIOD_NS, CameraNoiseConfig(seed=4)))
        truth = scene.forearm_in_camera()
    finally:
        scene.close()
    got, objects = _run("marker,forearm", frames)
    arms = [d for d in got[-1].detections if d.object_id == "user_forearm"]
    assert len(arms) == 1, [m.detections for m in got]
    arm = arms[0]
    assert arm.kind == "body_part" and arm.covariance is not None and arm.bbox
    assert np.linalg.norm(pose_matrix(arm.pose)[:3, 3] - truth[:3, 3]) < 0.02
    assert {"user_forearm", "user_head", "marker_7"} <= {o.object_id for o in objects[-1].objects}


def test_a_heavy_detector_in_its_own_process_gives_what_it_gives_in_the_service() -> None:
    from services.vision.detector_process import ProcessDetectorWorker
    from services.vision.detector_worker import HeavyJob
    from services.vision.detectors import FrameContext
    from services.vision.frame_inputs import RgbdFrame
    from services.vision.textured.eval_scene import EvaluationRig, seeded_can_views, stage_can_view

    rig = EvaluationRig(noise=CameraNoiseConfig(seed=3))
    try:
        stage_can_view(rig, seeded_can_views(1, 3, distance_m=(0.8, 0.8))[0])
        rgb, depth = rig.render()
        truth = rig.truth().position
        k = rig.intrinsics
    finally:
        rig.close()
    worker = ProcessDetectorWorker("can")
    try:
        job = HeavyJob(
            RgbdFrame(PERIOD_NS, rgb, depth, k), FrameContext(stamp_ns=PERIOD_NS), np.eye(4), np.zeros((6, 6)), 0
        )
        worker.submit(job)
        assert worker.busy and worker.pending is job
        result = worker.wait(300.0)
        assert result is not None and result.error is None and result.job is job
        assert not worker.busy
        (can,) = result.detections
        assert np.linalg.norm(pose_matrix(can.pose)[:3, 3] - truth) < 0.01
        worker._process.kill()  # a worker that dies is reported, then started again
        worker._process.join()
        worker.submit(job)
        result = worker.wait(300.0)
        assert result is not None and len(result.detections) == 1
    finally:
        worker.close()
    assert not worker._process.is_alive()
