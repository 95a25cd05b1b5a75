"""The six actions of seed 000: place or give, to the actor's left, centre or right.

Pure data. ``left`` is the partner S1 and the placing spot P1 (the actor's left, as in
:mod:`sim.layout`), ``centre`` S2 / P2, ``right`` S3 / P3.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

ActionKind = Literal["place", "give"]
Side = Literal["left", "centre", "right"]
ACTION_KINDS: tuple[ActionKind, ...] = ("place", "give")
SIDES: tuple[Side, ...] = ("left", "centre", "right")
PARTNER_OF_SIDE: dict[Side, str] = {"left": "S1", "centre": "S2", "right": "S3"}
SPOT_OF_SIDE: dict[Side, str] = {"left": "P1", "centre": "P2", "right": "P3"}


class UnknownActionError(ValueError):
    """An action kind or side that is not one of the six actions."""


@dataclass(frozen=True, order=True)
class Action:
    """One of the six actions, e.g. ``Action("give", "left")``; its :attr:`key` is ``give_left``."""

    kind: ActionKind
    side: Side

    def __post_init__(self) -> None:
        if self.kind not in ACTION_KINDS:
            raise UnknownActionError(f"action {self.kind!r} is not one of {list(ACTION_KINDS)}")
        if self.side not in SIDES:
            raise UnknownActionError(f"side {self.side!r} is not one of {list(SIDES)}")

    @property
    def key(self) -> str:
        return f"{self.kind}_{self.side}"

    @classmethod
    def from_key(cls, key: str) -> Action:
        """``"place_left"`` → ``Action("place", "left")``."""
        kind, _, side = key.partition("_")
        return cls(kind, side)  # type: ignore[arg-type]


ALL_ACTIONS: tuple[Action, ...] = tuple(Action(kind, side) for kind in ACTION_KINDS for side in SIDES)
"""The six actions in a fixed order: place left, centre, right, then give left, centre, right."""
