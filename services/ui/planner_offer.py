"""The stimuli the planner's state calls for (``planner/state``: ``display`` and ``offer``).

Seed 001 (section II-A): the display changes with the task state. ``display`` says what kind of
stimuli the HMD shows and ``offer`` which ones:

- ``objects`` / ``body_parts``: one stimulus over each offered object's image box (from
  ``vision/detections``; an object without a box now is placed in a row across the view);
- ``directions``: the four directional stimuli (forward, left, right, stop), as in section IV-A.1;
- ``none``: only ``stop``.

``stop`` is on offer in every state (a stop selection halts the robot whatever it does), always at
10 Hz; the other stimuli take 6, 8 and 9 Hz in the order ``offer`` lists them, so at most three
besides stop (the decoder tells four frequencies apart). The set changes (``set_id`` + 1) only
when the stimuli on offer change, not when a box moves.
"""

from __future__ import annotations

import logging
import math

from schemas.bci import Stimulus, StimulusKind
from schemas.planner import PlannerState
from schemas.registry import topic
from services.ui.offer import StimulusOffer
from services.ui.stimulus_file import StimulusMenu

log = logging.getLogger("surrogate.ui")
STOP_FREQUENCY_HZ = 10.0
OTHER_FREQUENCIES_HZ = (6.0, 8.0, 9.0)
DIRECTIONS = ("forward", "left", "right")
KIND_OF_DISPLAY: dict[str, StimulusKind] = {"objects": "object", "body_parts": "body_part", "directions": "direction"}
LABELS = {"user_head": "my head", "user_forearm": "my arm", "can": "can"}
PLANNER_SET = "planner"
PLANNER_SOURCE = topic("planner/state").name


def stop_stimulus() -> Stimulus:
    return Stimulus(id="stop", frequency_hz=STOP_FREQUENCY_HZ, phase_rad=1.5 * math.pi, kind="stop",
                    target="stop", label="stop")  # fmt: skip


def stimuli_for_state(state: PlannerState) -> tuple[Stimulus, ...]:
    """The stimuli ``state`` calls for, stop last; extra targets beyond three are left out (logged)."""
    kind = KIND_OF_DISPLAY.get(state.display)
    targets: list[str] = []
    if state.display == "directions":
        targets = [d for d in DIRECTIONS if not state.offer or d in state.offer]
    elif kind is not None:
        targets = [t for t in dict.fromkeys(state.offer) if t != "stop"]
    if len(targets) > len(OTHER_FREQUENCIES_HZ):
        log.warning("planner offers %s: only the first %d fit besides stop", targets, len(OTHER_FREQUENCIES_HZ))
        targets = targets[: len(OTHER_FREQUENCIES_HZ)]
    stimuli = [
        Stimulus(
            id=target,
            frequency_hz=freq,
            phase_rad=0.5 * math.pi * i,
            kind=kind or "object",
            target=target,
            label=LABELS.get(target, target.replace("_", " ")),
        )
        for i, (target, freq) in enumerate(zip(targets, OTHER_FREQUENCIES_HZ, strict=False))
    ]
    return (*stimuli, stop_stimulus())


class PlannerOffer(StimulusOffer):
    """A :class:`StimulusOffer` whose one set is rebuilt from each ``planner/state``."""

    def __init__(self, refresh_hz: float = 60.0) -> None:
        self._current: tuple[Stimulus, ...] = (stop_stimulus(),)
        super().__init__(StimulusMenu(sets={PLANNER_SET: self._current}, initial_set=PLANNER_SET,
                                      refresh_hz=refresh_hz, source=PLANNER_SOURCE))  # fmt: skip
        self.set_name = "waiting for the planner"

    def apply(self, state: PlannerState) -> bool:
        """Offer what ``state`` calls for; ``True`` if the stimuli on offer changed."""
        stimuli = stimuli_for_state(state)
        name = f"{state.state} ({state.display})"
        if stimuli == self._current:
            self.set_name = name
            return False
        self._current = stimuli
        self.menu = StimulusMenu(sets={PLANNER_SET: stimuli}, initial_set=PLANNER_SET,
                                 refresh_hz=self.menu.refresh_hz, source=PLANNER_SOURCE)  # fmt: skip
        self.set_name = name
        self.set_id += 1
        return True

    @property
    def stimuli(self) -> tuple[Stimulus, ...]:
        if not self.regions:
            return self._current
        return tuple(self._with_region(s) for s in self._current)

    def select(self, set_name: str) -> bool:  # the scenario mode's switch: not used here
        return False
