"""The tracker follows the can in a search window while the robot moves, and drops it when gone."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
from vision_can_fixtures import fixture_can_detector, fixture_can_model, fixture_rig  # noqa: F401 (fixtures)

from services.vision.textured.detector import CanDetector
from services.vision.textured.eval_scene import EvaluationRig, seeded_can_views, stage_can_view
from services.vision.textured.tracker import CanTracker
from sim.world import CAN_BODY


def test_the_can_is_tracked_in_its_window_while_the_robot_backs_away_then_lost(
    can_detector: CanDetector, rig: EvaluationRig
) -> None:
    stage_can_view(rig, seeded_can_views(1, seed=0, distance_m=(0.7, 0.7))[0])
    tracker = CanTracker(can_detector, max_misses=2)
    m = rig.model
    base = [m.jnt_qposadr[m.joint(n).id] for n in ("base_x", "base_y", "base_yaw")]
    heading = rig.data.qpos[base[2]]
    modes, errors, windows = [], [], []
    for _ in range(8):
        window = tracker.predicted_window()
        rgb, depth = rig.render()
        result = tracker.update(rgb, depth, rig.intrinsics)
        modes.append(tracker.mode_)
        assert result.detections, result.reason
        errors.append(1000 * np.linalg.norm(result.detections[0].position_m - rig.truth().position))
        if window is not None:  # the can was found inside the window it was searched in
            x, y, w, h = result.detections[0].box_xywh
            wx, wy, ww, wh = window
            windows.append(wx <= x and wy <= y and x + w <= wx + ww and y + h <= wy + wh)
        rig.data.qpos[base[0]] -= 0.02 * np.cos(heading)  # 2 cm back and 0.5° per frame
        rig.data.qpos[base[1]] -= 0.02 * np.sin(heading)
        rig.data.qpos[base[2]] += np.deg2rad(0.5)
    assert modes[0] == "detect" and all(mode == "track" for mode in modes[1:]), modes
    assert all(windows) and max(errors) < 10.0, errors
    rig.place_can(CAN_BODY, None, 0.0)  # the can disappears
    rgb, depth = rig.render()
    for misses in (1, 2, 3):
        assert tracker.update(rgb, depth, rig.intrinsics).detections == ()
        assert tracker.mode_ == "lost" and tracker.misses_ == misses
    assert tracker.last_ is None and tracker.predicted_window() is None
