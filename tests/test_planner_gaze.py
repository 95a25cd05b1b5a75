"""Where the planner looks in each state: the desk scanned until vision has the can, then the can;
level ahead while the user steers; the body part (or below the head until the forearm is seen);
goals sent on a change of state and again only when the remembered point moved."""

from __future__ import annotations

import numpy as np

from services.planner.gaze import DESK_SEARCH_IN_BASE_M, LEVEL_IN_CHEST_M, SEARCH_DWELL_S, GazeDirector
from services.planner.geometry import Pose2D
from services.planner.percepts import Percepts, base_to_chest


def _at(x: float, y: float, z: float) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = [x, y, z]
    return m


def test_the_desk_is_scanned_until_the_can_is_remembered_then_the_can_is_looked_at() -> None:
    gaze, p = GazeDirector("drink"), Percepts(robot=Pose2D(0.0, 0.0, 0.0))
    looked = []
    for k in range(6):
        goal = gaze.update(k * SEARCH_DWELL_S, "object_manipulation", p)
        assert goal is not None
        looked.append(goal.looking_at)
        expected = base_to_chest(DESK_SEARCH_IN_BASE_M[k % len(DESK_SEARCH_IN_BASE_M)])
        np.testing.assert_allclose(goal.point_in_chest_m, expected)
    assert looked == ["desk 0", "desk 1", "desk 2", "desk 0", "desk 1", "desk 2"]
    p.objects["can"] = _at(0.3, -0.1, -0.03)
    goal = gaze.update(6 * SEARCH_DWELL_S + 0.1, "object_manipulation", p)
    assert goal is not None and goal.looking_at == "can"
    np.testing.assert_allclose(goal.point_in_chest_m, base_to_chest(np.array([0.3, -0.1, -0.03])))


def test_goals_go_out_on_a_state_change_and_when_the_point_moves() -> None:
    gaze, p = GazeDirector("drink"), Percepts(robot=Pose2D(0.0, 0.0, 0.0))
    goal = gaze.update(0.0, "directional_navigation", p)
    assert goal is not None and np.allclose(goal.point_in_chest_m, LEVEL_IN_CHEST_M)
    assert gaze.update(1.0, "directional_navigation", p) is None  # the same point: nothing new
    p.objects["user_head"] = _at(2.0, 1.0, 0.5)
    goal = gaze.update(1.1, "targeted_navigation", p)
    assert goal is not None and goal.looking_at == "user_head"
    p.robot = Pose2D(0.02, 0.0, 0.0)  # moved 2 cm: under the resend distance
    assert gaze.update(2.0, "targeted_navigation", p) is None
    p.robot = Pose2D(0.10, 0.0, 0.0)
    goal = gaze.update(2.1, "targeted_navigation", p)
    assert goal is not None
    np.testing.assert_allclose(goal.point_in_chest_m, base_to_chest(np.array([1.9, 1.0, 0.5])))
    assert gaze.update(2.2, "failed", p) is None  # final states keep the last look


def test_the_forearm_is_looked_for_below_the_head_until_vision_has_it() -> None:
    gaze, p = GazeDirector("raise_arm"), Percepts(robot=Pose2D(0.0, 0.0, 0.0))
    assert gaze.update(0.0, "body_parts", p) is None  # nothing known: keep looking where it was
    p.objects["user_head"] = _at(1.5, 0.5, 0.5)
    goal = gaze.update(0.1, "body_parts", p)
    assert goal is not None and goal.looking_at == "below the head"
    np.testing.assert_allclose(goal.point_in_chest_m, base_to_chest(np.array([1.5, 0.5, 0.1])))
    p.objects["user_forearm"] = _at(1.4, 0.3, 0.1)
    goal = gaze.update(0.2, "touching", p)
    assert goal is not None and goal.looking_at == "user_forearm"
