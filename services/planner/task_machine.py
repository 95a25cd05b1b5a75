"""The task state machine of seed 001 (sections II-A, IV-C, V): what the HMD offers in each state,
what switches it, and which action each selection or event starts.

Pure and event-driven: the planner service feeds it the user's selections and what vision and the
controllers report, and carries out the :class:`Action` each :class:`Transition` names. Time comes
only from :meth:`TaskMachine.on_tick` (sim time), which also runs the timeouts.

drink:     object_manipulation --can--> grasping --grasp closed--> directional_navigation
           --marker seen--> body_parts --user_head--> targeted_navigation --arrived--> giving
           --motion done--> done
raise_arm: directional_navigation --marker seen--> body_parts --user_forearm--> targeted_navigation
           --arrived--> touching --touch (eq. 10)--> closing --closed--> lifting --done--> holding
           --5 s--> lowering --done--> returning --done--> done

``stop`` is on offer in every state. In directional navigation it is the paper's [0, 0] command;
anywhere else it halts the robot (state ``halted``, reason ``stop_selected``), from where the
directional stimuli let the user drive on. A failure (:data:`FAILURE_REASONS`) ends in ``failed``:
the base halted, the arm motion stopped, the reason on ``planner/state``. A selection that is not
on offer is ignored (counted); ``max_wrong_selections`` of them in a row fail with
``bci_wrong_command``, and no valid selection for ``selection_timeout_s`` in a state that waits for
one fails with ``bci_timeout``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from services.planner.directional import DIRECTIONS

Task = Literal["drink", "raise_arm"]
DisplayKind = Literal["objects", "directions", "body_parts", "none"]
ActionKind = Literal[
    "none", "navigate_directional", "navigate_targeted", "grasp", "give", "touch",
    "close_gripper", "lift", "hold", "lower", "return", "halt",
]  # fmt: skip
FAILURE_REASONS = (
    "bci_timeout", "bci_wrong_command", "detection_lost", "grasp_slipped", "out_of_reach", "motion_failed", "motion_timeout",
    "navigation_failed",
)  # fmt: skip
STOP_REASON = "stop_selected"
HEAD, FOREARM = "user_head", "user_forearm"
AWAITING_SELECTION = ("object_manipulation", "directional_navigation", "body_parts", "halted")
NEEDS_DETECTION = ("grasping", "giving", "touching")
"""States whose action servoes on vision's object pose from the camera (eq. 9), not the map."""


@dataclass(frozen=True)
class Action:
    """What the planner must start: ``kind`` and its arguments (``direction`` of directional
    navigation, ``target`` body part or object, ``object_id`` to grasp or give, ``reason`` of a
    halt, ``duration_s`` of a hold)."""

    kind: ActionKind
    direction: str = ""
    target: str = ""
    object_id: str = ""
    reason: str = ""
    duration_s: float = 0.0


NO_ACTION = Action("none")


@dataclass(frozen=True)
class Transition:
    """The machine after an event: ``state``, what the HMD shows (``display``, ``offer``), the
    ``target`` of the task, the ``reason`` of a halt or failure, a ``detail`` for people, the
    ``action`` to start (``none`` if nothing new) and whether the state ``changed``."""

    state: str
    display: DisplayKind
    offer: tuple[str, ...]
    action: Action = NO_ACTION
    target: str = ""
    reason: str = ""
    detail: str = ""
    changed: bool = True

    def planner_state_fields(self) -> dict[str, object]:
        """The fields of ``schemas.planner.PlannerState`` this transition fills."""
        return {
            "state": self.state,
            "target": self.target,
            "detail": self.detail,
            "display": self.display,
            "offer": list(self.offer),
            "reason": self.reason,
        }


@dataclass
class TaskMachine:
    """The state machine of one ``task``; ``objects`` the recognised objects offered at the start
    (more come with :meth:`on_objects_seen`), ``selection_timeout_s`` [s], ``max_wrong_selections``
    in a row before failing, ``hold_s`` how long the raised arm is held [s]."""

    task: Task = "drink"
    objects: tuple[str, ...] = ("can",)
    selection_timeout_s: float = 60.0
    max_wrong_selections: int = 3
    hold_s: float = 5.0
    state: str = field(init=False, default="idle")
    target: str = field(init=False, default="")
    held_object: str = field(init=False, default="")
    reason: str = field(init=False, default="")
    wrong_selections: int = field(init=False, default=0)
    _wrong_in_a_row: int = field(init=False, default=0)
    now_s: float = field(init=False, default=0.0)
    _entered_s: float = field(init=False, default=0.0)

    def __post_init__(self) -> None:
        if self.task not in ("drink", "raise_arm"):
            raise ValueError(f"unknown task {self.task!r}; choose 'drink' or 'raise_arm'")
        if not (self.selection_timeout_s > 0 and self.hold_s > 0 and self.max_wrong_selections >= 1):
            raise ValueError(
                f"need selection_timeout_s > 0, hold_s > 0 [s] and max_wrong_selections >= 1, got "
                f"{self.selection_timeout_s}, {self.hold_s}, {self.max_wrong_selections}"
            )

    # --- what the HMD shows -------------------------------------------------------------------
    def display(self) -> DisplayKind:
        return {
            "object_manipulation": "objects",
            "directional_navigation": "directions",
            "halted": "directions",
            "body_parts": "body_parts",
        }.get(self.state, "none")  # type: ignore[return-value]

    def offer(self) -> tuple[str, ...]:
        """Stimulus targets on offer now; ``stop`` always."""
        if self.state == "object_manipulation":
            return (*self.objects, "stop")
        if self.state in ("directional_navigation", "halted"):
            return tuple(DIRECTIONS)
        if self.state == "body_parts":
            return (HEAD if self.held_object else FOREARM, "stop")
        return ("stop",)

    def snapshot(self, action: Action = NO_ACTION, detail: str = "", changed: bool = True) -> Transition:
        return Transition(self.state, self.display(), self.offer(), action, self.target, self.reason, detail, changed)

    # --- events -------------------------------------------------------------------------------
    def start(self, now_s: float = 0.0) -> Transition:
        """Leave ``idle``: drink offers the objects, raise-arm the directions."""
        self.now_s = now_s
        if self.state != "idle":
            return self._ignored("start")
        if self.task == "drink":
            return self._enter("object_manipulation", NO_ACTION, "select the object to take")
        return self._enter(
            "directional_navigation", Action("navigate_directional", direction="stop"), "steer to the user"
        )

    def on_tick(self, now_s: float) -> Transition:
        """Sim time moves on: the selection timeout and the end of the hold."""
        if now_s < self.now_s:
            raise ValueError(f"sim time went backwards: {now_s} s after {self.now_s} s")
        self.now_s = now_s
        waited = now_s - self._entered_s
        if self.state in AWAITING_SELECTION and waited > self.selection_timeout_s:
            return self.on_failure("bci_timeout")
        if self.state == "holding" and waited >= self.hold_s:
            return self._enter("lowering", Action("lower", target=FOREARM), "lowering the arm")
        return self.snapshot(changed=False)

    def on_objects_seen(self, object_ids: tuple[str, ...]) -> Transition:
        """Vision recognised these objects: each gets a stimulus while objects are on display."""
        self.objects = tuple(dict.fromkeys(object_ids))
        return self.snapshot(changed=False, detail="objects updated")

    def on_intent(self, target: str) -> Transition:
        """The user selected ``target`` (a stimulus); ``stop`` is :meth:`on_stop`."""
        if target == "stop":
            return self.on_stop()
        if target not in self.offer():
            self.wrong_selections += 1
            self._wrong_in_a_row += 1
            if self._wrong_in_a_row >= self.max_wrong_selections:
                return self.on_failure("bci_wrong_command")
            return self.snapshot(changed=False, detail=f"ignored {target!r}: not on offer {list(self.offer())}")
        self._wrong_in_a_row = 0
        if self.state == "object_manipulation":
            self.target = target
            return self._enter("grasping", Action("grasp", object_id=target), f"grasping the {target}")
        if self.state in ("directional_navigation", "halted"):
            self._entered_s = self.now_s  # a valid selection restarts the timeout
            return self._enter("directional_navigation", Action("navigate_directional", direction=target), target)
        # body_parts
        self.target = target
        return self._enter("targeted_navigation", Action("navigate_targeted", target=target), f"to the {target}")

    def on_marker_seen(self) -> Transition:
        """Vision localised the user's marker: the display switches to the body parts (the base stops)."""
        if self.state != "directional_navigation":
            return self._ignored("marker seen")
        return self._enter("body_parts", Action("navigate_directional", direction="stop"), "select a body part")

    def on_navigation_done(self) -> Transition:
        """Targeted navigation arrived at M*: the interaction starts."""
        if self.state != "targeted_navigation":
            return self._ignored("navigation done")
        if self.target == HEAD:
            give = Action("give", target=HEAD, object_id=self.held_object)
            return self._enter("giving", give, f"bringing the {self.held_object} to the mouth")
        return self._enter("touching", Action("touch", target=FOREARM), "touching the forearm from above")

    def on_grasp_closed(self) -> Transition:
        """The gripper closed on its object (the can, or the touched forearm)."""
        if self.state == "grasping":
            self.held_object = self.target
            self.target = ""
            return self._enter(
                "directional_navigation", Action("navigate_directional", direction="stop"), "look for the user"
            )
        if self.state == "closing":
            return self._enter("lifting", Action("lift", target=FOREARM), "raising the arm")
        return self._ignored("grasp closed")

    def on_touch(self) -> Transition:
        """The wrist force exceeded τF (eq. 10) while touching: close the gripper."""
        if self.state != "touching":
            return self._ignored("touch")
        return self._enter("closing", Action("close_gripper", target=FOREARM), "closing on the forearm")

    def on_motion_done(self) -> Transition:
        """The arm motion of the current state finished."""
        if self.state == "giving":
            return self._enter("done", NO_ACTION, "the drink is served")
        if self.state == "lifting":
            return self._enter("holding", Action("hold", target=FOREARM, duration_s=self.hold_s), "holding the arm up")
        if self.state == "lowering":
            return self._enter("returning", Action("return", target=FOREARM), "back to the first waypoint")
        if self.state == "returning":
            return self._enter("done", NO_ACTION, "the arm was raised")
        return self._ignored("motion done")

    def on_detection_lost(self) -> Transition:
        """Vision lost the object an interaction servoes on (navigation uses the map and goes on)."""
        if self.state in NEEDS_DETECTION:
            return self.on_failure("detection_lost")
        return self._ignored("detection lost")

    def on_failure(self, reason: str) -> Transition:
        """Something failed: halt everything, say why."""
        if reason not in FAILURE_REASONS:
            raise ValueError(f"unknown failure reason {reason!r}; choose one of {list(FAILURE_REASONS)}")
        if self.state in ("failed", "done"):
            return self._ignored(f"failure {reason}")
        self.reason = reason
        return self._enter("failed", Action("halt", reason=reason), f"failed: {reason}")

    def on_stop(self) -> Transition:
        """The user selected stop: the base halts (within one step, by the step gate) in every state."""
        if self.state == "directional_navigation":
            self._entered_s = self.now_s
            return self._enter("directional_navigation", Action("navigate_directional", direction="stop"), "stop")
        if self.state in ("failed", "done", "idle"):
            return self.snapshot(Action("halt", reason=STOP_REASON), "already still", changed=False)
        self.reason = STOP_REASON
        return self._enter("halted", Action("halt", reason=STOP_REASON), "stopped by the user")

    # --- helpers --------------------------------------------------------------------------------
    def _enter(self, state: str, action: Action, detail: str) -> Transition:
        changed = state != self.state
        if changed:
            self._entered_s = self.now_s
        if state not in ("halted", "failed"):
            self.reason = ""
        self.state = state
        return self.snapshot(action, detail, changed=changed)

    def _ignored(self, event: str) -> Transition:
        return self.snapshot(detail=f"ignored {event} in state {self.state}", changed=False)
