"""Test helper: one human model and one planner per test session (fitting takes a few seconds)."""

from __future__ import annotations

from functools import lru_cache

from services.limbs.kinematics import RobotKinematics
from services.limbs.plans import MotionPlanner
from services.motion.demonstrations.generator import generate_demonstrations
from services.motion.human_model import HumanMotionModel

TRIALS, SEED = 6, 0


@lru_cache(maxsize=1)
def human_model() -> HumanMotionModel:
    return HumanMotionModel().fit(generate_demonstrations(TRIALS, seed=SEED))


@lru_cache(maxsize=1)
def kinematics() -> RobotKinematics:
    return RobotKinematics()


def planner() -> MotionPlanner:
    """A fresh planner (own cache) on the shared model and kinematics."""
    return MotionPlanner(human_model(), kinematics())
