"""One control tick of the planner, without the bus: percepts in, the task machine's transitions,
the executor's commands out, and where to look (:mod:`services.planner.gaze`).

:meth:`PlannerNode.tick` feeds the machine (in this order): the sim time (timeouts), the objects
vision recognised (they get stimuli), the user's selections (``bci/intent``), the marker seen
(the display switches to the body parts), a lost detection during an interaction, a slipped
grasp, then the executor's events; every action a transition names goes to the executor. It
returns what to publish (:class:`TickOutput`); ``state_changed`` says when ``planner/state`` must
go out at once.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

from schemas.bci import Intent
from services.planner.commands import BaseCommand
from services.planner.executor import ArmGoal, Event, Executor
from services.planner.gaze import GazeDirector, LookGoal
from services.planner.percepts import Percepts
from services.planner.task_machine import NEEDS_DETECTION, TaskMachine, Transition

log = logging.getLogger("surrogate.planner")
MARKER_TARGET = "user_head"
HAND = "right"


@dataclass
class TickOutput:
    transition: Transition
    state_changed: bool
    velocity: BaseCommand | None
    arm_goals: list[ArmGoal] = field(default_factory=list)
    grasps: list[str] = field(default_factory=list)
    phase: str = ""
    detail: str = ""
    look: LookGoal | None = None


class PlannerNode:
    """``machine`` and ``executor`` driven by ``percepts`` (which the caller keeps fed)."""

    def __init__(
        self,
        machine: TaskMachine,
        executor: Executor,
        marker_max_age_s: float = 0.5,
        detection_lost_after_s: float = 3.0,
    ) -> None:
        self.machine = machine
        self.executor = executor
        self.percepts = Percepts()
        self.marker_max_age_s = marker_max_age_s
        self.detection_lost_after_s = detection_lost_after_s
        self.intents: list[Intent] = []
        self._started = False
        self._was_holding = False
        self._objects: tuple[str, ...] = ()
        self.gaze = GazeDirector(machine.task)

    def tick(self, now_ns: int) -> TickOutput:
        now_s = now_ns * 1e-9
        transitions: list[Transition] = []
        if not self._started:
            self._started = True
            self.machine.objects = ()
            transitions.append(self.machine.start(now_s))
        transitions.append(self.machine.on_tick(now_s))
        objects = tuple(
            sorted(o for o in self.percepts.objects if o in self.percepts.in_view and not o.startswith("user_"))
        )
        if objects and objects != self._objects:  # a recognised object keeps its stimulus once seen
            self._objects = tuple(dict.fromkeys((*self._objects, *objects)))
            transitions.append(self.machine.on_objects_seen(self._objects))
        for intent in self.intents:
            log.info("intent %s (%s) in state %s", intent.target, intent.kind, self.machine.state)
            transitions.append(self.machine.on_intent(intent.target))
        self.intents = []
        state = self.machine.state
        if state == "directional_navigation" and self.percepts.seen_within(
            MARKER_TARGET, now_ns, self.marker_max_age_s
        ):
            transitions.append(self.machine.on_marker_seen())
        watched = self.machine.target if state in NEEDS_DETECTION else ""
        remembered = self.executor.arm_params.use_memory and watched in self.percepts.objects
        if watched and not remembered and not self.percepts.seen_within(watched, now_ns, self.detection_lost_after_s):
            transitions.append(self.machine.on_detection_lost())
        holding = bool(self.percepts.holding.get(HAND))
        if self._was_holding and not holding and self.machine.held_object and self.machine.state not in ("done",):
            transitions.append(self.machine.on_failure("grasp_slipped"))
        self._was_holding = holding
        self._start_actions(transitions, now_s)
        out = self.executor.step(now_s, self.percepts)
        for event in out.events:
            new = self._on_event(event)
            transitions.append(new)
            self._start_actions([new], now_s)
        changed = any(t.changed for t in transitions) or any(t.detail.startswith("objects") for t in transitions)
        last = transitions[-1]
        final = self.machine.snapshot(detail=next((t.detail for t in reversed(transitions) if t.changed), last.detail))
        look = self.gaze.update(now_s, final.state, self.percepts)
        return TickOutput(final, changed, out.velocity, out.arm_goals, out.grasps, out.phase, final.detail, look)

    def _start_actions(self, transitions: list[Transition], now_s: float) -> None:
        for t in list(transitions):
            if t.action.kind == "none":
                continue
            log.info(
                "state %s: %s %s", t.state, t.action.kind, t.action.direction or t.action.target or t.action.reason
            )
            for event in self.executor.start(t.action, now_s, self.percepts):
                follow = self._on_event(event)
                transitions.append(follow)
                if follow.action.kind != "none":
                    self.executor.start(follow.action, now_s, self.percepts)

    def _on_event(self, event: Event) -> Transition:
        m = self.machine
        log.info("event %s %s in state %s", event.kind, event.reason, m.state)
        if event.kind == "navigation_done":
            return m.on_navigation_done()
        if event.kind == "grasp_closed":
            return m.on_grasp_closed()
        if event.kind == "touch":
            return m.on_touch()
        if event.kind == "motion_done":
            return m.on_motion_done()
        if event.kind == "detection_lost":
            return m.on_detection_lost()
        return m.on_failure(event.reason or "motion_failed")
