"""When to turn scores into a command: an idle (no-control) state, agreeing windows, dead time.

A wrong command moves a robot next to a disabled person, so the rule prefers no command to a
wrong one. A window *votes* for class ``k`` when ``k`` has the highest per-class z-score (scores
normalised against unlabelled rest, :mod:`services.ssvep.normalization`), that z-score reaches
``threshold_z`` and it leads the runner-up by ``margin_z``. A command is issued when
``agreeing_windows`` consecutive windows vote for the same class; anything else (no vote, a vote
for another class) is the idle state and restarts the count. After a command nothing is issued
for ``dead_time_s`` (the same gaze would otherwise select again as the window slides on), and
the same class is not commanded again until a window stops voting for it (the gaze left).

How the defaults were chosen (2.0 s windows decoded every 0.125 s, see
:class:`services.ssvep.online.OnlineDecoderConfig`): a grid over window length (1.0-2.0 s, and
1.0/1.5/2.0 s windows fused by averaging their z-scores), hop (0.125, 0.25 s), agreeing windows
(1-5), ``threshold_z`` (2.5-7), ``margin_z`` (0.5-2), median/MAD versus rest-quantile scaling,
and a leaky CUSUM accumulator of z-scores, on 24 development subjects (seeds 0-23, typical
preset, 648 commands of a 3 s open-loop gaze, 81 min of rest; FBCCA scores precomputed once per
subject, rules replayed on them). A shorter hop helped at every false-activation rate (at the old
rule's 0.01/min: 30-34 % within 2.5 s instead of 23 %: windows 0.125 s apart confirm sooner);
window fusion, quantile scaling and the accumulator did no better than one 2 s window. The operating point keeps the
5-minute idle test's requirement (no intent from a seeded idle stream) plausible rather than
sitting at the issue's 0.3/min limit: z >= 5.5, lead >= 2, 3 agreeing windows, 1.5 s dead time
gave 45 % of those commands within 2.5 s of gaze arrival at 0.05 false activations per minute of
rest and 0.6 % wrong (the previous rule, hop 0.25 s, z >= 6, 3 windows, 2 s dead time: 23 %,
0.01/min, 0 %). Looser points trade rest safety for speed along a smooth curve (z 5, 2 windows:
54 %, 0.18/min). The kept rule was then re-measured closed loop
(``python -m services.experiments.bci_closed_loop``) on those and on unseen subjects, and in the
stack; docs/bci.md gives the figures.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class DecisionConfig:
    threshold_z: float = 5.5
    """Lowest z-score (against rest) of the winning class for a window to vote."""
    margin_z: float = 2.0
    """Lowest lead of the winning class's z-score over the runner-up's."""
    agreeing_windows: int = 3
    """Consecutive windows that must vote for the same class (dwell)."""
    dead_time_s: float = 1.5
    """No command within this time after a command [s]."""
    rearm_on_idle: bool = True
    """After a command for class ``k``, command ``k`` again only once a window has not voted for
    ``k``: a gaze that stays on a stimulus selects it once."""

    def __post_init__(self) -> None:
        if self.agreeing_windows < 1:
            raise ValueError(f"agreeing_windows must be >= 1, got {self.agreeing_windows}")
        if self.dead_time_s < 0:
            raise ValueError(f"dead_time_s must be >= 0, got {self.dead_time_s}")


class DecisionRule:
    """Stateful decision over a sequence of windows; :meth:`update` once per decoded window."""

    def __init__(self, cfg: DecisionConfig | None = None) -> None:
        self.cfg = cfg or DecisionConfig()
        self._candidate: int | None = None
        self._streak = 0
        self._last_command_s = -np.inf
        self._blocked: int | None = None

    def vote(self, z_scores: np.ndarray) -> int | None:
        """The class this window votes for, or ``None`` (idle)."""
        z = np.asarray(z_scores, dtype=float)
        if z.size == 0 or not np.all(np.isfinite(z)):
            return None
        order = np.argsort(z)[::-1]
        best = int(order[0])
        runner_up = float(z[order[1]]) if z.size > 1 else -np.inf
        if z[best] >= self.cfg.threshold_z and z[best] - runner_up >= self.cfg.margin_z:
            return best
        return None

    def update(self, z_scores: np.ndarray, time_s: float) -> int | None:
        """Feed one window's z-scores (n_classes,) ending at ``time_s`` [s]; the class to command or ``None``."""
        choice = self.vote(z_scores)
        if self._blocked is not None and choice != self._blocked:
            self._blocked = None  # the gaze left the last selected stimulus
        if time_s - self._last_command_s < self.cfg.dead_time_s or (choice is not None and choice == self._blocked):
            self._candidate, self._streak = None, 0
            return None
        if choice is None or choice != self._candidate:
            self._candidate, self._streak = choice, 0
        if choice is None:
            return None
        self._streak += 1
        if self._streak >= self.cfg.agreeing_windows:
            self._last_command_s = time_s
            self._candidate, self._streak = None, 0
            self._blocked = choice if self.cfg.rearm_on_idle else None
            return choice
        return None

    def reset(self, new_classes: bool = False) -> None:
        """Forget the running vote (not the dead time): after a gap, or (``new_classes``) when a
        new stimulus set gives the class indices new meanings."""
        self._candidate, self._streak = None, 0
        if new_classes:
            self._blocked = None


ETRCA_DECISION = DecisionConfig(threshold_z=3.5, margin_z=1.0, agreeing_windows=3, dead_time_s=1.5)
"""The rule for the calibrated ensemble-TRCA decoder (``--decoder etrca``), tuned on the development
subjects for folded templates (the calibration default; z 3.0 suited the plain templates); see
docs/bci.md."""

HYBRID_DECISION = DecisionConfig(threshold_z=3.5, margin_z=1.0, agreeing_windows=3, dead_time_s=1.5)
"""The rule for ensemble TRCA and filter-bank CCA combined (``--decoder etrca+fbcca``: 2 s windows,
eTRCA on five nested tails, folded templates, rest statistics refitted every 5 s). Chosen on the
development subjects (seeds 0-23, closed loop): 2 agreeing windows gave 84.9 % within 2.5 s at
0.31 false activations/min, 3 windows 82.1 % at 0.25/min; the 3-window rule keeps a margin below
the 0.3/min limit. docs/bci.md has the grid and the unseen subjects' figures."""

TDCA_DECISION = DecisionConfig(threshold_z=3.75, margin_z=1.0, agreeing_windows=3, dead_time_s=1.5)
"""The rule for the calibrated TDCA decoder on its own (``--decoder tdca``, 1.5 s windows, rest not
refitted). Chosen on the development subjects (closed loop): z 3.5 gave 84.7 % within 2.5 s at
0.28 false activations/min and 0.9 % wrong, at the limits; z 3.75 gives 79.7 % at 0.20/min and
0.6 % wrong, and 0.08/min over 25 idle minutes. docs/bci.md has the figures."""

TDCA_HYBRID_DECISION = DecisionConfig(threshold_z=3.5, margin_z=1.0, agreeing_windows=3, dead_time_s=1.5)
"""The rule for TDCA and filter-bank CCA combined (``--decoder tdca+fbcca``: as ``etrca+fbcca`` with
TDCA on the five nested tails; 2 s windows, rest refitted every 5 s). Chosen on the development
subjects (seeds 0-23, closed loop) and on idle rest: z 3.25 gave 85.4 % within 2.5 s at 0.10 false
activations/min of session rest but 0.40/min over 25 idle minutes; z 3.5 gives 83.5 % at 0.04/min
and 0.2/min idle. docs/bci.md has the grid and the unseen subjects' figures."""

DEFAULT_RULES: dict[str, DecisionConfig] = {
    "fbcca": DecisionConfig(),
    "cca": DecisionConfig(),
    "etrca": ETRCA_DECISION,
    "etrca+fbcca": HYBRID_DECISION,
    "tdca": TDCA_DECISION,
    "tdca+fbcca": TDCA_HYBRID_DECISION,
}
"""Each online decoder's default rule (their z-scores have different tails, so one rule does not fit all)."""
