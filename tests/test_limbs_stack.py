"""The running stack: the sim in lockstep and the four limb controllers, each its own process on a
real router, one human-like goal (give right) sent with a common start, recorded and scored."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pytest

from schemas.planner import MotionStatus
from schemas.robot import JointCommand
from services.experiments.harness import read_recording
from services.experiments.placing_giving import build_parser, movements, run, schedule
from services.experiments.placing_giving_scores import score_movement
from services.limbs.kinematics import RobotKinematics
from services.limbs.plans import MotionPlanner
from services.motion.actions import Action
from services.motion.demonstrations.generator import generate_demonstrations
from services.motion.human_model import HumanMotionModel
from services.motion.model_file import save_model
from services.motion.workspace_map import WorkspaceMap

pytestmark = pytest.mark.slow


def test_one_action_through_the_lockstep_stack(tmp_path: Path) -> None:
    args: argparse.Namespace = build_parser().parse_args(["--out", str(tmp_path), "--spacing-s", "3.0"])
    model = HumanMotionModel().fit(generate_demonstrations(4, seed=0))
    model_path = save_model(tmp_path / "human_motion.npz", model)
    recording = run(args, model_path, schedule([Action("give", "right")], ["human_like"], 3.0))
    statuses = [r.message for r in read_recording(recording, types=(MotionStatus,))]
    ends = {(s.limb, s.state) for s in statuses if isinstance(s, MotionStatus) and s.state != "running"}
    assert {(limb, "succeeded") for limb in ("eyes", "head", "torso", "right_arm")} <= ends, ends
    groups = {
        r.message.group for r in read_recording(recording, types=(JointCommand,)) if isinstance(r.message, JointCommand)
    }
    assert groups == {"eyes", "head", "torso", "right_arm"}
    kinematics = RobotKinematics()
    (movement,), _ = movements(recording, MotionPlanner(model, kinematics))
    scores = score_movement(model, kinematics, movement)
    assert scores["complete"]
    assert scores["head"]["rms_angle_error_deg"] < 1.0 and scores["torso"]["rms_angle_error_deg"] < 0.5, scores
    assert scores["wrist_path_error"] < 0.02, scores
    # the wrist ends where the (mapped) human model ends: the model's own endpoint is a mean of 4 trials
    series = scores["_series"]
    model_end = WorkspaceMap().human_to_robot(series["human_wrist"][-1])
    assert np.linalg.norm(series["wrist"][-1] - model_end) < 0.005
