"""The observer names the action from the start of a human movement it has not seen."""

from __future__ import annotations

import numpy as np
import pytest

from services.motion.actions import Action
from services.motion.demonstrations.generator import generate_demonstrations
from services.motion.gmr import NotFittedError
from services.motion.observer import ActionObserver, Observation


@pytest.fixture(scope="module")
def observer() -> ActionObserver:
    return ActionObserver().fit(generate_demonstrations(8, seed=100))


def test_names_unseen_actions_from_the_first_40_percent(observer: ActionObserver) -> None:
    unseen = generate_demonstrations(4, seed=200)
    right = [observer.predict(Observation.from_demonstration(d), 0.4 * d.duration_s) == d.action for d in unseen]
    assert np.mean(right) >= 0.9
    # and it needs more than the very first samples: at motion onset every action looks alike
    early = [observer.predict(Observation.from_demonstration(d), 0.02) == d.action for d in unseen]
    assert np.mean(early) < np.mean(right)


def test_earliest_fraction_is_where_it_settles(observer: ActionObserver) -> None:
    d = generate_demonstrations(1, seed=300, actions=(Action("give", "right"),))[0]
    obs = Observation.from_demonstration(d)
    fraction = observer.earliest_correct_fraction(obs, d.action)
    assert 0.0 < fraction <= 0.5
    assert observer.predict(obs, fraction * d.duration_s) == d.action


def test_bad_use_is_named() -> None:
    d = generate_demonstrations(1, seed=0)[0]
    with pytest.raises(NotFittedError, match="not fitted"):
        ActionObserver().predict(Observation.from_demonstration(d), 0.5)
    with pytest.raises(ValueError, match="two or more actions"):
        ActionObserver().fit([d])
