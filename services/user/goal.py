"""A simulated user who wants something: it attends whatever stimulus on offer serves its goal.

Seed 001's two experiments: ``drink`` (select the can, steer the robot towards oneself, select
one's head) and ``raise-arm`` (steer the robot towards oneself, select one's forearm). The user
stands in for a person who sees the room, so it knows where the robot and itself are (ground
truth, :class:`RoomView`); it never talks to the planner: what it wants reaches the robot only as
gaze → EEG → decoder → intent.

Each tick :meth:`GoalUser.update` decides what the user wants now (:func:`wanted_stimulus`):

- an object or body part of its goal on offer (``can`` before ``user_head`` for ``drink``), not
  yet selected in this set;
- with the directional stimuli on offer, a direction from what it sees (:func:`wanted_direction`):
  towards the spot ``front_spot_m`` in front of itself (where the robot can see the HMD's marker),
  there turn the robot to face itself; turn when the aim is off the robot's heading, forward when
  roughly ahead, stop when
  close (and, stopped close by with the directions still on offer, a turn towards itself: the
  robot has not seen the marker yet, e.g. after a halt); with hysteresis that anticipates the BCI's latency, and nothing to select while the
  command in force (the last direction the decoder issued) is already the wanted one;
- otherwise nothing (it rests).

It then shifts gaze (a :class:`~services.user.gaze.GazeShift` delay), dwells until the decoder
selects the stimulus (or gives up after ``max_dwell_s``), looks away. Mistakes at a seeded rate,
per command: a late fixation (``late_s`` more before the gaze arrives) or a wrong one (another
stimulus on offer, for ``wrong_fixation_s``, before the right one). Pure logic.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from schemas.bci import Intent, Stimulus, StimulusSet
from services.user.behaviour import Gaze
from services.user.gaze import GazeShift

GOAL_TARGETS: dict[str, tuple[str, ...]] = {"drink": ("can", "user_head"), "raise-arm": ("user_forearm",)}
"""Each goal's object and body-part stimuli, in the order the user wants them."""
DIRECTIONS = ("forward", "left", "right", "stop")


class GoalError(ValueError):
    """An unknown goal."""


def check_goal(goal: str) -> str:
    if goal not in GOAL_TARGETS:
        raise GoalError(f"goal {goal!r} is not one of {list(GOAL_TARGETS)}")
    return goal


@dataclass(frozen=True)
class RoomView:
    """What the user sees of the room: the robot's planar pose and its own head, world frame."""

    robot_xy: tuple[float, float]
    """[m]"""
    robot_yaw_rad: float
    """Heading about +z [rad], 0 along world +x."""
    user_xy: tuple[float, float]
    """The user's head [m]."""
    user_facing_rad: float | None = None
    """Where the user faces [rad] (world), if known: the robot is brought in front of the user, where
    it can see the HMD's marker."""

    @property
    def distance_m(self) -> float:
        return math.hypot(self.user_xy[0] - self.robot_xy[0], self.user_xy[1] - self.robot_xy[1])

    @property
    def bearing_rad(self) -> float:
        """Where the user is from the robot's heading [rad], positive to the robot's left."""
        return self.bearing_to(self.user_xy)

    def bearing_to(self, xy: tuple[float, float]) -> float:
        heading = math.atan2(xy[1] - self.robot_xy[1], xy[0] - self.robot_xy[0])
        return math.remainder(heading - self.robot_yaw_rad, 2 * math.pi)

    def front_spot(self, distance_m: float) -> tuple[float, float] | None:
        """The point ``distance_m`` in front of the user [m], where the robot sees the marker."""
        if self.user_facing_rad is None:
            return None
        f = self.user_facing_rad
        return (self.user_xy[0] + distance_m * math.cos(f), self.user_xy[1] + distance_m * math.sin(f))


@dataclass(frozen=True)
class GoalParams:
    max_dwell_s: float = 8.0
    reaction_s: float = 0.3
    between_commands_s: float = 1.0
    turn_beyond_rad: float = math.radians(30.0)
    """Going forward (or stopped), turn once the user is this far off the heading."""
    forward_within_rad: float = math.radians(22.0)
    """Turning, go forward once the user is this close to the heading: ω* (0.15 rad/s) times the
    ~2.5 s a selection takes is 21°, so the turn ends near zero bearing."""
    front_spot_m: float = 1.6
    """The user steers the robot to this far in front of itself first, then turns it to face it."""
    spot_radius_m: float = 0.35
    stop_within_m: float = 1.3
    """Stop the robot when it is this close to the user's head [m] (the planner takes over once it
    sees the marker; a person would not let the robot walk into them)."""
    late_rate: float = 0.0
    late_s: float = 2.0
    wrong_rate: float = 0.0
    wrong_fixation_s: float = 1.0


def wanted_direction(view: RoomView, in_force: str, params: GoalParams) -> str:
    """The direction the user wants with ``in_force`` the command the robot executes now."""
    if view.distance_m < params.stop_within_m:
        # close by with the directions still on offer (the robot has not seen the marker, e.g. after
        # a halt): turn it until it faces oneself, then stop
        if abs(view.bearing_rad) < params.forward_within_rad or in_force == "forward":
            return "stop"
        return "left" if view.bearing_rad > 0 else "right"
    turning = in_force in ("left", "right")
    limit = params.forward_within_rad if turning else params.turn_beyond_rad
    bearing = view.bearing_rad
    spot = view.front_spot(params.front_spot_m)
    if spot is not None:
        if math.hypot(spot[0] - view.robot_xy[0], spot[1] - view.robot_xy[1]) > params.spot_radius_m:
            bearing = view.bearing_to(spot)  # first in front of the user
        elif abs(bearing) < params.forward_within_rad:
            return "stop"  # in front of the user, facing it: the robot sees the marker
        else:
            return "left" if bearing > 0 else "right"
    if abs(bearing) > limit:
        return "left" if bearing > 0 else "right"
    return "forward"


def wanted_stimulus(
    goal: str,
    offer: StimulusSet | None,
    view: RoomView | None,
    in_force: str,
    selected: set[str],
    params: GoalParams,
) -> Stimulus | None:
    """The stimulus on ``offer`` that serves ``goal`` now, or ``None`` (nothing to select)."""
    if offer is None:
        return None
    by_target = {s.target: s for s in offer.stimuli}
    for target in GOAL_TARGETS[goal]:
        if target in by_target and target not in selected:
            return by_target[target]
    if view is None or not any(s.kind == "direction" for s in offer.stimuli):
        return None
    direction = wanted_direction(view, in_force, params)
    if direction == in_force:
        return None
    return by_target.get(direction)


class Phase(StrEnum):
    IDLE = "idle"
    WRONG = "wrong"
    """A wrong fixation (a mistake) before the right one."""
    SHIFT = "shift"
    DWELL = "dwell"
    REACT = "react"
    GAP = "gap"


@dataclass
class Selection:
    """One command the user made: what it wanted, when its gaze arrived, when the decoder agreed."""

    stimulus_id: str
    set_id: int
    wanted_s: float
    gaze_arrival_s: float | None = None
    selected_s: float | None = None
    mistake: str = ""


@dataclass
class GoalUser:
    goal: str
    gaze_shift: GazeShift
    params: GoalParams = field(default_factory=GoalParams)
    seed: int = 0
    phase: Phase = Phase.IDLE
    in_force: str = "stop"
    """The direction command the robot executes, as the user last saw the decoder issue it."""
    selections: list[Selection] = field(default_factory=list)
    _selected: dict[int, set[str]] = field(default_factory=dict)
    _until_s: float = 0.0
    _target: Stimulus | None = None
    _wrong: Stimulus | None = None
    _set_id: int = -1

    def __post_init__(self) -> None:
        check_goal(self.goal)
        self._rng = np.random.default_rng(self.seed)

    def on_intent(self, intent: Intent, now_s: float) -> None:
        """The decoder selected something (the user sees the robot respond)."""
        if intent.kind in ("direction", "stop"):
            self.in_force = intent.target
        self._selected.setdefault(intent.set_id, set()).add(intent.target)
        ours = self._target is not None and intent.stimulus_id == self._target.id and intent.set_id == self._set_id
        if ours and self.phase in (Phase.WRONG, Phase.SHIFT, Phase.DWELL):
            self.selections[-1].selected_s = now_s
            self.phase, self._until_s = Phase.REACT, now_s + self.params.reaction_s

    def update(self, now_s: float, offer: StimulusSet | None, view: RoomView | None) -> Gaze:
        """Advance to sim time ``now_s`` [s] with ``offer`` on display and ``view`` of the room."""
        set_id = offer.set_id if offer is not None else 0
        if offer is not None and set_id != self._set_id and not any(s.kind == "direction" for s in offer.stimuli):
            self.in_force = "stop"  # the planner stops the base when the display leaves directions
        selected = self._selected.get(set_id, set())
        wanted = wanted_stimulus(self.goal, offer, view, self.in_force, selected, self.params)
        if self.phase in (Phase.WRONG, Phase.SHIFT, Phase.DWELL) and (
            wanted is None or self._target is None or wanted.id != self._target.id or set_id != self._set_id
        ):
            self.phase = Phase.IDLE  # what the user wants changed under its gaze: decide again
        if self.phase is Phase.IDLE and wanted is not None:
            self._start(now_s, wanted, offer.stimuli if offer is not None else (), set_id)
        if self.phase is Phase.WRONG and now_s >= self._until_s:
            self.phase, self._until_s = Phase.SHIFT, now_s + self.gaze_shift.sample()
        if self.phase is Phase.SHIFT and now_s >= self._until_s:
            self.phase, self.selections[-1].gaze_arrival_s = Phase.DWELL, self._until_s
            self._until_s += self.params.max_dwell_s
        if self.phase is Phase.DWELL and now_s >= self._until_s:
            self.phase, self._until_s = Phase.GAP, now_s + self.params.between_commands_s  # gave up
        if self.phase is Phase.REACT and now_s >= self._until_s:
            self.phase, self._until_s = Phase.GAP, now_s + self.params.between_commands_s
        if self.phase is Phase.GAP and now_s >= self._until_s:
            self.phase = Phase.IDLE
        return self._gaze(set_id)

    def _start(self, now_s: float, wanted: Stimulus, stimuli: Sequence[Stimulus], set_id: int) -> None:
        self._target, self._set_id = wanted, set_id
        draw = float(self._rng.random())
        others = [s for s in stimuli if s.id != wanted.id]
        selection = Selection(wanted.id, set_id, now_s)
        delay = self.gaze_shift.sample()
        if draw < self.params.late_rate:
            selection.mistake, delay = "late", delay + self.params.late_s
        elif draw < self.params.late_rate + self.params.wrong_rate and others:
            self._wrong = others[int(self._rng.integers(len(others)))]
            selection.mistake = f"wrong:{self._wrong.id}"
            self.selections.append(selection)
            self.phase, self._until_s = Phase.WRONG, now_s + delay + self.params.wrong_fixation_s
            return
        self.selections.append(selection)
        self.phase, self._until_s = Phase.SHIFT, now_s + delay

    def _gaze(self, set_id: int) -> Gaze:
        if self.phase is Phase.WRONG and self._wrong is not None:
            return Gaze(self._set_id, self._wrong, f"{self.goal}: wrong fixation")
        if self.phase in (Phase.DWELL, Phase.REACT) and self._target is not None:
            return Gaze(self._set_id, self._target, f"{self.goal}: select {self._target.target}")
        return Gaze(set_id, None, "rest")
