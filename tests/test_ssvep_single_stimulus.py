"""A lone stimulus on offer (``stop`` while the robot acts): by default stop is as easy to give alone
as beside other stimuli (the rule's threshold, idle references); with the opt-in stricter threshold
rest windows that the rule alone would take for a selection are rejected and a gaze still selects
it; with several stimuli the rule sees exactly the offered columns as before."""

from __future__ import annotations

import numpy as np
from test_ssvep_online import Session

from services.eeg.stimuli import StimulusTiming
from services.ssvep.decision import DecisionRule
from services.ssvep.online import OnlineDecoderConfig
from services.ssvep.single_stimulus import STRICT_SINGLE_STIMULUS_THRESHOLD_Z, offered_columns_z, single_stimulus_z

STOP = (StimulusTiming("stop", 10.0, 0.0),)


def test_the_lone_class_must_reach_the_threshold_and_lead_the_idle_references() -> None:
    assert np.isnan(single_stimulus_z(np.array([1.0, 0.0, 0.0, 7.9]), 3, 8.0, 2.0)[0])  # below threshold
    assert np.isnan(single_stimulus_z(np.array([1.0, 7.5, 0.0, 9.0]), 3, 8.0, 2.0)[0])  # leads by 1.5 < 2
    assert single_stimulus_z(np.array([1.0, 6.5, 0.0, 9.0]), 3, 8.0, 2.0)[0] == 9.0
    z = np.array([1.0, 2.0, 3.0, 4.0])
    np.testing.assert_array_equal(offered_columns_z(z, [1, 3], 8.0, 2.0), [2.0, 4.0])  # several: unchanged


def test_by_default_a_lone_stop_needs_only_the_rules_threshold() -> None:
    """By default a lone stop needs only the rule's own threshold (the stricter bar is opt-in), and a
    gaze at stop is selected within 2.5 s."""
    session = Session(seed=0)
    assert session.decoder.cfg.single_stimulus_threshold_z is None
    session.synth.show_stimuli(STOP, 0.0)
    session.decoder.set_stimuli(2, STOP)
    session.run_until(session.decoder.cfg.rest_calibration_s + 2.5)
    assert session.decoder.rule.cfg.threshold_z < STRICT_SINGLE_STIMULUS_THRESHOLD_Z
    start = session.now_s
    session.synth.attend("stop", start)
    session.run_until(start + 4.0)
    picks = session.selections(start)
    assert [s for _, s in picks] == ["stop"] and picks[0][0] - start <= 2.5


def test_with_the_strict_threshold_a_rest_window_the_rule_would_select_is_rejected_and_a_gaze_still_selects() -> None:
    """Development subject 0 at rest for 2 min with stop alone on offer: the rule by itself issues a
    false stop (z 8.7); the decoder with the strict lone-stimulus threshold issues none, and a gaze
    at stop is selected within 2.5 s."""
    session = Session(seed=0, cfg=OnlineDecoderConfig(single_stimulus_threshold_z=STRICT_SINGLE_STIMULUS_THRESHOLD_Z))
    session.synth.show_stimuli(STOP, 0.0)
    session.decoder.set_stimuli(2, STOP)
    session.run_until(session.decoder.cfg.rest_calibration_s + 2.5 + 120.0)
    rule_alone = DecisionRule(session.decoder.rule.cfg)
    rest = [w for w in session.windows if w.normalized is not None]
    false_by_the_rule = [w for w in rest if rule_alone.update(np.asarray(w.normalized), w.end_time_s) is not None]
    assert len(false_by_the_rule) >= 1  # the case is real: the margin test alone rejects nothing
    assert session.selections() == []
    start = session.now_s
    session.synth.attend("stop", start)
    session.run_until(start + 4.0)
    picks = session.selections(start)
    assert [s for _, s in picks] == ["stop"] and picks[0][0] - start <= 2.5
