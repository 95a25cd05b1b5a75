"""The baseline's reference motion: a straight minimum-jerk wrist, a head that turns all the way to
each gaze target with iKinGazeCtrl's times, and a torso left to the IK."""

from __future__ import annotations

import numpy as np
import pytest

from services.motion import quaternions as Q
from services.motion.actions import Action
from services.motion.baseline_model import baseline_demonstration
from services.motion.demonstrations.generator import generate_demonstrations
from services.motion.gaze_chain import Fixation
from services.motion.observer import ActionObserver, Observation
from services.motion.scene_geometry import human_targets


def test_straight_wrist_full_head_turn_resting_torso() -> None:
    action = Action("place", "left")
    fixations = [Fixation("object", 0.0, 0.3), Fixation("final", 0.3, 1.5)]
    base = baseline_demonstration(action, fixations, 1.5, 200.0)
    targets = human_targets(action)
    np.testing.assert_allclose(base.wrist_m[-1], targets.wrist_goal_m, atol=1e-12)
    chord = targets.wrist_goal_m - targets.object_m
    off_line = np.cross(base.wrist_m - targets.object_m, chord / np.linalg.norm(chord))
    assert np.max(np.linalg.norm(off_line, axis=1)) < 1e-12  # straight, unlike the human's
    yaw = Q.to_euler_ypr(base.head_xyzw)[:, 0]
    assert yaw[-1] > np.deg2rad(20)  # the head alone points at the spot (the human shares it with the eyes)
    at = {s: round(s * 200) for s in (0.3 + 0.75, 0.3 + 0.2)}
    assert abs(yaw[at[1.05]] - yaw[-1]) < 1e-9 and abs(yaw[at[0.5]] - yaw[-1]) > 1e-3  # neck takes 0.75 s
    np.testing.assert_allclose(base.torso_xyzw, np.tile([0, 0, 0, 1.0], (len(base.torso_xyzw), 1)))
    with pytest.raises(ValueError, match="needs the fixation sequence"):
        baseline_demonstration(action, [], 1.5)


def test_the_observer_reads_the_human_model_earlier_than_the_baseline() -> None:
    observer = ActionObserver().fit(generate_demonstrations(6, seed=100))
    humans = generate_demonstrations(3, seed=200)
    baselines = [baseline_demonstration(d.action, d.fixations, d.duration_s, 120.0) for d in humans]

    def accuracy(demos: list) -> float:  # type: ignore[type-arg]
        return float(
            np.mean(
                [observer.predict(Observation.from_demonstration(d), 0.4 * d.duration_s) == d.action for d in demos]
            )
        )

    assert accuracy(humans) >= 0.9 > accuracy(baselines)
