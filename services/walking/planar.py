"""The planar stand-in for the walking pattern generator: velocity requests, one walking step at a time.

Seed 001 walks with a pattern generator (IV-C) that takes a new desired velocity only when a step
of dt = 0.7 s ends. Until a walking pattern generator exists here, the sim's planar base (a
unicycle) carries the robot, and :class:`PlanarWalker` gives it the same timing: each
``planner/base_velocity`` request goes through the :class:`~services.planner.step_gate.StepGate`,
clamped to the walk's bounds (eq. 2), and the command in force goes to ``cmd/base_velocity``.

A planner that stops talking must not leave the robot walking: with no request for
``request_timeout_s`` the walker requests ``stop`` itself (it too takes effect at the step's end).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from services.planner.commands import STOP, BaseCommand, clamp
from services.planner.step_gate import STEP_PERIOD_S, StepGate


@dataclass(frozen=True)
class WalkerOutput:
    command: BaseCommand
    """The command in force now: what ``cmd/base_velocity`` must say."""
    changed: bool
    """It differs from the previous tick's (publish at once)."""
    note: str = ""
    """Why the walker acted on its own (a timed-out planner), for the log."""


class PlanarWalker:
    """``request`` on each ``planner/base_velocity``, ``step`` on each tick; times in [s] of sim time."""

    def __init__(self, period_s: float = STEP_PERIOD_S, request_timeout_s: float = 3 * STEP_PERIOD_S) -> None:
        if not request_timeout_s > 0:
            raise ValueError(f"request_timeout_s must be > 0 [s], got {request_timeout_s}")
        self.gate = StepGate(period_s=period_s)
        self.request_timeout_s = request_timeout_s
        self._last_request_s = -math.inf
        self._timed_out = True
        self._previous: BaseCommand = STOP

    def request(self, v_mps: float, w_rps: float, now_s: float) -> BaseCommand:
        """A velocity request [m/s, rad/s]; returns it clamped to the walk's bounds (non-finite: stop)."""
        cmd = clamp(BaseCommand(v_mps, w_rps)) if math.isfinite(v_mps) and math.isfinite(w_rps) else STOP
        self.gate.request(cmd, now_s)
        self._last_request_s, self._timed_out = now_s, False
        return cmd

    def step(self, now_s: float) -> WalkerOutput:
        note = ""
        if not self._timed_out and now_s - self._last_request_s > self.request_timeout_s:
            self._timed_out = True
            if not (self.gate.current(now_s).is_stop and self.gate.pending is None):
                self.gate.request(STOP, now_s)
                note = f"no planner/base_velocity for {now_s - self._last_request_s:.2f} s: stopping at the step's end"
        command = self.gate.current(now_s)
        changed = command != self._previous
        self._previous = command
        return WalkerOutput(command, changed, note)
