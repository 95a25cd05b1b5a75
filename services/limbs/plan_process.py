"""A limb's plans computed in a child process, so planning never holds the tick's GIL.

:class:`PlanProcess` starts one worker process (``spawn``: the parent holds Zenoh's threads, which
a ``fork`` would copy mid-flight) that builds its own :class:`~services.limbs.plans.MotionPlanner`
from the parent's human model, task-conditioned models and period (pickled once, at start), and
then runs :func:`~services.limbs.goal_preparation.prepare_goal` for each goal sent to it over the
executor's pipe. Results come back as futures. The computation is the same code on the same
inputs as in the parent, so the plan is bit-identical whatever the timing
(``tests/test_limbs_background_planning.py`` compares it with the in-tick plan).

The constructor waits until the worker is up (imports, kinematics and planner built: a few
seconds), so the first goal's plan is not late because of the start-up.
"""

from __future__ import annotations

import multiprocessing
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from services.limbs.goal_preparation import PreparedGoal, prepare_goal
from services.limbs.goals import CheckedGoal, GoalRefused
from services.limbs.kinematics import RobotKinematics
from services.limbs.plans import MotionPlanner
from services.limbs.rate_limits import JointRateLimits
from services.motion.human_model import HumanMotionModel
from services.motion.task_conditioned import TaskConditionedModel

START_TIMEOUT_S = 300.0
"""How long the constructor waits for the worker to be ready [s of wall time] (a loaded machine)."""


@dataclass(frozen=True)
class LimbPlanning:
    """Everything the worker needs to prepare one limb's goals (pickled once, at its start)."""

    human_model: HumanMotionModel
    conditioned: dict[str, TaskConditionedModel]
    limb: str
    limits: JointRateLimits
    planner_period_s: float
    period_s: float
    delay_s: float
    time_constants_s: np.ndarray
    inertia_terms_s2: np.ndarray


_worker_state: tuple[LimbPlanning, MotionPlanner] | None = None


def _start_worker(planning: LimbPlanning) -> None:
    global _worker_state
    planner = MotionPlanner(planning.human_model, RobotKinematics(), planning.planner_period_s, planning.conditioned)
    _worker_state = (planning, planner)


def _ready() -> bool:
    return _worker_state is not None


def _prepare(checked: CheckedGoal) -> PreparedGoal | GoalRefused:
    assert _worker_state is not None, "the plan worker was not initialised"
    p, planner = _worker_state
    return prepare_goal(
        checked, planner, p.limb, p.limits, p.period_s, p.delay_s, p.time_constants_s, p.inertia_terms_s2
    )


class PlanProcess:
    """One child process preparing ``planning.limb``'s goals, one at a time, in submission order."""

    def __init__(self, planning: LimbPlanning) -> None:
        self._executor = ProcessPoolExecutor(
            1, mp_context=multiprocessing.get_context("spawn"), initializer=_start_worker, initargs=(planning,)
        )
        if not self._executor.submit(_ready).result(timeout=START_TIMEOUT_S):
            raise RuntimeError(f"the {planning.limb} plan worker did not initialise")

    def submit(self, checked: CheckedGoal) -> Future[PreparedGoal | GoalRefused]:
        """The goal's prepared plan (or its refusal), computed in the worker."""
        return self._executor.submit(_prepare, checked)

    def close(self) -> None:
        """Stop the worker (a plan under way is abandoned)."""
        self._executor.shutdown(wait=False, cancel_futures=True)
