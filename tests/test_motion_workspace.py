"""The workspace map: normalised coordinates round-trip, the scaled human scene lands on the robot's
targets, and the iCub's arm figures it uses match the simulated model."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from services.motion.actions import ALL_ACTIONS
from services.motion.scene_geometry import human_targets, robot_targets, world_to_chest
from services.motion.workspace_map import ICUB_ARM_LENGTH_M, ICUB_RIGHT_SHOULDER_M, WorkspaceMap


def test_round_trip_and_scale() -> None:
    ws = WorkspaceMap()
    p = np.random.default_rng(0).normal(size=(20, 3)) * 0.3
    np.testing.assert_allclose(ws.robot_to_human(ws.human_to_robot(p)), p, atol=1e-12)
    assert ws.scale == pytest.approx(ICUB_ARM_LENGTH_M / ws.human_arm_length_m)
    assert ws.path_error(ws.human_to_robot(p), p) == pytest.approx(0.0, abs=1e-12)
    shifted = ws.human_to_robot(p) + np.array([0.05 * ICUB_ARM_LENGTH_M, 0, 0])
    assert ws.path_error(shifted, p) == pytest.approx(0.05)


def test_human_goals_map_onto_the_robots_targets() -> None:
    ws = WorkspaceMap()
    for action in ALL_ACTIONS:
        np.testing.assert_allclose(
            ws.human_to_robot(human_targets(action).wrist_goal_m), robot_targets(action).wrist_goal_m
        )


def test_bad_points_are_named() -> None:
    with pytest.raises(ValueError, match=r"shape \(3,\) or \(n, 3\)"):
        WorkspaceMap().human_to_robot(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="arm lengths must be positive"):
        WorkspaceMap(robot_arm_length_m=0.0)


def test_icub_arm_figures_match_the_simulated_model() -> None:
    from services.sim.physics import Simulation
    from sim import layout as L
    from sim.scene import SceneConfig

    sim = Simulation(SceneConfig.at(L.ACTOR_STANCE, base_mode="planar"))
    mujoco.mj_forward(sim.model, sim.data)
    body = {name: world_to_chest(sim.data.body(name).xpos) for name in ("r_shoulder_1", "r_elbow_1", "r_hand")}
    np.testing.assert_allclose(body["r_shoulder_1"], ICUB_RIGHT_SHOULDER_M, atol=2e-3)
    length = np.linalg.norm(body["r_elbow_1"] - body["r_shoulder_1"]) + np.linalg.norm(
        body["r_hand"] - body["r_elbow_1"]
    )
    assert length == pytest.approx(ICUB_ARM_LENGTH_M, abs=2e-3)


def test_gaze_targets_have_places() -> None:
    targets = robot_targets(ALL_ACTIONS[3])
    np.testing.assert_array_equal(targets.point_of("face"), targets.face_m)
    with pytest.raises(ValueError, match="'elbow' is not one of"):
        targets.point_of("elbow")
