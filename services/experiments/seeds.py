"""Subject seed lists on the command line: ``"0-23"``, ``"1000-1002,2000"``."""

from __future__ import annotations


def parse_seeds(text: str) -> list[int]:
    """``"0-3,10"`` -> ``[0, 1, 2, 3, 10]``; raises ``ValueError`` naming a part that is not a seed or range."""
    seeds: list[int] = []
    for part in text.replace(" ", "").split(","):
        lo, _, hi = part.partition("-")
        if not lo.isdigit() or (hi and not hi.isdigit()) or (hi and int(hi) < int(lo)):
            raise ValueError(f"seed list {text!r}: {part!r} is not a seed or a range like 1000-1002")
        seeds += list(range(int(lo), int(hi or lo) + 1))
    return seeds


DEVELOPMENT_SEEDS_BELOW = 100
"""Seeds below this are development seeds: defaults and thresholds are chosen on them (the BCI
decoders on subjects 0-23, the can detector's on view seed 1 with the camera noise on)."""
HELD_OUT_SEEDS_FROM = 1000
"""Seeds from this on are held out: no default was tuned on them; a figure on them is reported once."""
