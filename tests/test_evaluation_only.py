"""Ground truth stays with evaluation: a session that is not an evaluator or the user's stand-in
cannot subscribe to ``truth/*`` or ``user/attention``, typed or raw, and is told why."""

from __future__ import annotations

import pytest

from schemas.registry import evaluation_only_keys
from services.bus import open_bus
from services.bus_api import EvaluationOnlyError
from services.config import BusConfig
from services.memory_bus import MemoryBus


def test_evaluation_only_keys_are_the_flagged_topics() -> None:
    keys = evaluation_only_keys()
    assert "surrogate/truth/can" in keys and "surrogate/user/attention" in keys
    assert not any(k.startswith("surrogate/sim/") for k in keys)


@pytest.mark.parametrize("name, param", [("truth/{entity}", "can"), ("truth/{entity}", None), ("user/attention", None)])
def test_a_service_is_refused_with_the_reason(name: str, param: str | None) -> None:
    bus = MemoryBus()
    with pytest.raises(EvaluationOnlyError, match="for evaluation only; this session's role is 'service'") as caught:
        bus.subscribe(name, param)
    assert "role 'evaluator'" in str(caught.value)  # says how to do it right


def test_raw_subscriptions_that_would_see_truth_are_refused_too() -> None:
    bus = MemoryBus()
    with pytest.raises(EvaluationOnlyError, match=r"surrogate/\*\*"):
        bus.subscribe_raw("**", lambda k, p: None)
    with pytest.raises(EvaluationOnlyError):
        bus.subscribe_raw("truth/*", lambda k, p: None)
    bus.subscribe_raw("sim/**", lambda k, p: None)()  # nothing evaluation-only below sim/


def test_evaluators_and_the_user_stand_in_may_read_it() -> None:
    MemoryBus(role="evaluator").subscribe("truth/{entity}", "can").close()
    MemoryBus(role="user_standin").subscribe("user/attention").close()
    MemoryBus(role="evaluator").subscribe_raw("**", lambda k, p: None)()
    with pytest.raises(ValueError, match="unknown bus role 'god'"):
        MemoryBus(role="god")


def test_on_the_real_bus_a_service_subscribing_to_truth_can_gets_a_clear_error(router: BusConfig) -> None:
    with open_bus(router.model_copy(update={"role": "service"})) as bus:
        with pytest.raises(EvaluationOnlyError, match=r"a subscription to surrogate/truth/can reads ground truth"):
            bus.subscribe("truth/{entity}", "can")
        bus.subscribe("sim/joint_states").close()  # the session is still fine
    with open_bus(router) as evaluator:  # the fixture's role: tests are evaluators
        evaluator.subscribe("truth/{entity}", "can").close()
