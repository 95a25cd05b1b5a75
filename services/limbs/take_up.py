"""When a limb takes a goal up: a tick fixed by the goal's start (sim time), not by when it arrived,
so a run's timing does not depend on how fast the sender's loop went."""

from __future__ import annotations

PLAN_ALLOWANCE_S = 0.25
"""Sim time a background plan is given before the tick that takes it up [s] (the arm's plan takes
about 0.1 s of wall time on a quiet core)."""
TAKE_UP_LEAD_S = 1.0
"""A goal is taken up this long before its start when it arrives early enough [s]: the take-up
tick (and with it the lead-in) is then fixed by the goal's start alone, not by when it arrived."""


def take_up_ns(start_ns: int, arrival_ns: int, allowance_ns: int, lead_ns: int) -> int:
    """The tick a goal is taken up at: ``start − lead`` when that leaves the plan its allowance
    after the arrival (independent of the arrival), else ``arrival + allowance``, never after the start."""
    return min(start_ns, max(start_ns - lead_ns, arrival_ns + allowance_ns))
