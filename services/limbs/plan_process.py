"""A limb's plans computed in a child process, so planning never holds the tick's GIL.

:class:`PlanProcess` starts one worker process (``spawn``: the parent holds Zenoh's threads, which
a ``fork`` would copy mid-flight) that builds its own :class:`~services.limbs.plans.MotionPlanner`
from the parent's human model, task-conditioned models and period (pickled once, at start), and
then runs :func:`~services.limbs.goal_preparation.prepare_goal` for each goal sent to it over the
executor's pipe. Results come back as futures. The computation is the same code on the same
inputs as in the parent, so the plan is bit-identical whatever the timing
(``tests/test_limbs_background_planning.py`` compares it with the in-tick plan).

The service spawns the worker first, so that its imports overlap the parent's own start-up, and
waits until it has built its planner before its first tick (:meth:`PlanProcess.wait_ready`), so
the first goal's plan is not late because of the start-up.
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


def _import_planning() -> None:
    """The worker's initialiser: the modules are imported by unpickling this function's module."""


def _configure(planning: LimbPlanning) -> bool:
    global _worker_state
    planner = MotionPlanner(planning.human_model, RobotKinematics(), planning.planner_period_s, planning.conditioned)
    _worker_state = (planning, planner)
    return True


def _prepare(checked: CheckedGoal) -> PreparedGoal | GoalRefused:
    assert _worker_state is not None, "the plan worker was not configured"
    p, planner = _worker_state
    return prepare_goal(
        checked, planner, p.limb, p.limits, p.period_s, p.delay_s, p.time_constants_s, p.inertia_terms_s2
    )


class PlanProcess:
    """One child process preparing one limb's goals, one at a time, in submission order.

    The process is spawned at construction and imports the planner's modules meanwhile (so that
    overlaps the parent's own start-up); :meth:`configure` hands it the limb's planning and
    :meth:`wait_ready` waits until it has built its planner."""

    def __init__(self) -> None:
        self._executor = ProcessPoolExecutor(
            1, mp_context=multiprocessing.get_context("spawn"), initializer=_import_planning
        )
        self._configured: Future[bool] | None = None
        self._executor.submit(bool)  # spawns the worker now

    def configure(self, planning: LimbPlanning) -> None:
        self._configured = self._executor.submit(_configure, planning)

    def wait_ready(self, timeout_s: float = START_TIMEOUT_S) -> None:
        """Block until the worker has built its planner (a few seconds; more on a loaded machine)."""
        if self._configured is None or not self._configured.result(timeout=timeout_s):
            raise RuntimeError("the plan worker was not configured: call configure() first")

    def submit(self, checked: CheckedGoal) -> Future[PreparedGoal | GoalRefused]:
        """The goal's prepared plan (or its refusal), computed in the worker after its configuration."""
        if self._configured is None:
            raise RuntimeError("the plan worker was not configured: call configure() first")
        return self._executor.submit(_prepare, checked)

    def close(self) -> None:
        """Stop the worker (a plan under way is abandoned)."""
        self._executor.shutdown(wait=False, cancel_futures=True)
