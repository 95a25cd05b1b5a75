"""The decision when only one stimulus is on offer (e.g. ``stop`` alone while the robot acts).

With one class, the rule's margin over the runner-up (:mod:`services.ssvep.decision`) has nothing
to compare with, so any rest window whose z-score crosses ``threshold_z`` votes: the planner's
experiments saw a false ``stop`` at z 7.2 with the user at rest. Two checks replace it:

- **idle references**: the decoder scores every calibrated frequency whatever is on offer; the
  ones not on offer are classes the user cannot be looking at, so they stand in for "idle". The
  offered class must lead the best of them by the rule's ``margin_z``: a rest window that lifts
  every frequency's score (broadband activity, an artefact) is rejected, a real SSVEP lifts only
  its own frequency (and its harmonics, none of which is another calibrated frequency here);
- optionally **a stricter threshold** (:data:`STRICT_SINGLE_STIMULUS_THRESHOLD_Z` instead of the
  rule's; ``surrogate ssvep --single-stimulus-threshold-z``). Not the default: on development
  seeds 0-7 it removed the one false stop in 2 min of rest but cut the lone stops selected within
  8 s from 6/8 to 3/8, and a stop the user cannot give is worse next to a person than a task
  halted by a false one. Lone stops need a better detector (e.g. a longer dwell, or a rest class
  fitted from the calibration's rest); until then the stop stays as easy to give alone as beside
  other stimuli.

Only used with fewer than two stimuli on offer: with several the rule is unchanged (the BCI
experiments' figures do not move).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

STRICT_SINGLE_STIMULUS_THRESHOLD_Z = 8.0
"""The stricter z-score a lone stimulus may be asked to reach (the rule's default is 5.5; the false
stop seen in the raise-arm run of development seed 0 had 7.2). Opt-in, see the module docstring."""


def single_stimulus_z(z_all: np.ndarray, column: int, threshold_z: float, margin_z: float) -> np.ndarray:
    """The one-class z-scores (1,) to feed the rule: the offered class's z if it reaches
    ``threshold_z`` and leads every other calibrated frequency (``z_all`` (n,), the offered one at
    ``column``) by ``margin_z``, else NaN (the rule reads a non-finite window as idle)."""
    z = np.asarray(z_all, float)
    own = float(z[column])
    others = np.delete(z, column)
    lead = own - float(np.max(others)) if others.size else np.inf
    return np.array([own if own >= threshold_z and lead >= margin_z else np.nan])


def offered_columns_z(z_all: np.ndarray, columns: Sequence[int], threshold_z: float, margin_z: float) -> np.ndarray:
    """What the rule sees: the offered columns of ``z_all``, through :func:`single_stimulus_z`
    when there is only one."""
    if len(columns) == 1:
        return single_stimulus_z(z_all, columns[0], threshold_z, margin_z)
    return np.asarray(z_all, float)[list(columns)]
