"""``surrogate vision`` on the real router beside the sim and the camera, in lockstep: every
camera frame processed once, the camera pose and detections published, nothing read from
``truth/*`` (the bus would refuse it)."""

from __future__ import annotations

from pathlib import Path

import pytest

from schemas.vision import Detections
from services.experiments.harness import RunContext, RunSpec, read_recording, run_stack, service
from services.experiments.vision_closed_loop import START

pytestmark = pytest.mark.slow
SIM_SECONDS = 3.0


def test_vision_processes_every_camera_frame_and_sees_the_hmd_marker(tmp_path: Path) -> None:
    x, y, yaw = START
    spec = RunSpec(
        name="vision_loopback",
        out_dir=tmp_path,
        services={
            "camera": service("surrogate", "camera"),
            "vision": service("surrogate", "vision", "--detectors", "marker", ready_timeout_s=120.0),
            "sim": service(
                "surrogate",
                "sim",
                "--base-mode",
                "planar",
                "--robot-x",
                str(x),
                "--robot-y",
                str(y),
                "--robot-yaw",
                str(yaw),
                "--lockstep",
                "--lockstep-wait-for",
                "camera,vision",
                "--rtf",
                "0",
                depends_on=("router", "recorder", "camera", "vision"),
            ),
        },
        wall_timeout_s=600,
    )

    def done(ctx: RunContext) -> bool:
        return ctx.clock.now_s() >= SIM_SECONDS

    outcome = run_stack(spec, done)
    frames: list[int] = []
    poses: list[int] = []
    detections: list[Detections] = []
    topics = {"sim/camera/rgb", "vision/camera_pose", "vision/detections", "vision/objects"}
    objects = 0
    for item in read_recording(outcome.recording, topics):
        stamp = item.message.header.stamp_ns  # type: ignore[attr-defined]
        if item.topic == "sim/camera/rgb":
            frames.append(stamp)
        elif item.topic == "vision/camera_pose":
            poses.append(stamp)
        elif item.topic == "vision/detections":
            assert isinstance(item.message, Detections)
            detections.append(item.message)
        else:
            objects += 1
    assert len(frames) >= 30
    # every camera frame but the newest (processed on the tick after it arrives) once, in order
    assert poses == sorted(set(poses))
    assert set(frames[:-1]) <= set(poses) <= set(frames)
    assert objects == len(poses) == len(detections)
    seen = [d for d in detections if any(x.object_id == "user_head" for x in d.detections)]
    assert len(seen) >= 0.9 * len(detections)  # the robot faces the marker 1.2 m away
    head = next(x for x in seen[-1].detections if x.object_id == "user_head")
    assert head.map_pose is not None and head.covariance is not None
    log = outcome.log_file.read_text()
    assert "vision frame skipped" not in log
