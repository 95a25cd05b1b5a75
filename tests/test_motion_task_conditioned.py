"""Beyond the paper: a partner seated between the demonstrated seats is served by the conditioned model."""

from __future__ import annotations

import numpy as np
import pytest

from services.motion import quaternions as Q
from services.motion.actions import Action
from services.motion.demonstrations.generator import GeneratorSettings, generate_demonstrations, generate_trial
from services.motion.scene_geometry import human_targets, seat_bearing_of_side
from services.motion.task_conditioned import ConditionedTrajectory, TaskConditionedModel
from services.motion.workspace_map import WorkspaceMap

GIVE = tuple(Action("give", side) for side in ("left", "centre", "right"))


@pytest.fixture(scope="module")
def model() -> TaskConditionedModel:
    return TaskConditionedModel("give").fit(generate_demonstrations(5, seed=7, actions=GIVE))


def _yaw_extreme(q: np.ndarray, towards: float) -> float:
    yaw = Q.to_euler_ypr(q)[:, 0]
    return float(yaw.max() if towards >= 0 else yaw.min())


def _part_yaw_extreme(trajectory: ConditionedTrajectory, part: str, towards: float) -> float:
    """Torso yaw, or head yaw in the actor frame (torso + neck), at its extreme towards the seat."""
    q = trajectory.torso_xyzw if part == "torso" else Q.multiply(trajectory.torso_xyzw, trajectory.head_xyzw)
    return _yaw_extreme(q, towards)


@pytest.mark.parametrize("seat_deg", [37.5, -37.5])
def test_an_intermediate_seat_gets_its_goal_and_yaws_between_the_neighbours(
    model: TaskConditionedModel, seat_deg: float
) -> None:
    seat = np.deg2rad(seat_deg)
    ws = WorkspaceMap()
    trajectory = model.trajectory(seat)
    goal = human_targets(Action("give", "centre"), seat_bearing_rad=seat).wrist_goal_m
    assert np.linalg.norm(ws.human_to_robot(trajectory.wrist_m[-1]) - ws.human_to_robot(goal)) < 0.01  # m, robot
    side = "left" if seat > 0 else "right"
    neighbours = [model.trajectory(seat_bearing_of_side("centre")), model.trajectory(seat_bearing_of_side(side))]
    for part in ("torso", "head"):
        low, high = sorted(_part_yaw_extreme(n, part, seat) for n in neighbours)
        assert low < _part_yaw_extreme(trajectory, part, seat) < high, part


def test_it_matches_humans_generated_at_that_seat(model: TaskConditionedModel) -> None:
    seat = np.deg2rad(37.5)
    rng = np.random.default_rng(99)
    humans = [generate_trial(Action("give", "left"), rng, GeneratorSettings(), seat_bearing_rad=seat) for _ in range(6)]
    trajectory = model.trajectory(seat)
    human_final = np.mean([Q.to_euler_ypr(d.torso_xyzw)[-1, 0] for d in humans])
    # linear blending in φ overshoots the humans' super-linear torso yaw a little (16° against 12.5°)
    assert abs(Q.to_euler_ypr(trajectory.torso_xyzw)[-1, 0] - human_final) < np.deg2rad(5.0)


def test_outside_the_arc_and_a_single_seat_are_refused(model: TaskConditionedModel) -> None:
    with pytest.raises(ValueError, match="does not extrapolate"):
        model.trajectory(np.deg2rad(80.0))
    with pytest.raises(ValueError, match="two or more seats"):
        TaskConditionedModel("give").fit(generate_demonstrations(2, seed=1, actions=GIVE[:1]))
    with pytest.raises(ValueError, match="off the arc of seats"):
        human_targets(Action("give", "left"), seat_bearing_rad=np.deg2rad(90.0))
