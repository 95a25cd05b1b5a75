"""The ui offers what ``planner/state`` calls for: objects over their boxes, directions, stop always."""

from __future__ import annotations

import time

from schemas.base import Header, Pose
from schemas.planner import PlannerState
from schemas.vision import Detection, Detections
from services.ui.config import UiConfig
from services.ui.planner_offer import PlannerOffer, stimuli_for_state
from tests.test_ui_service import Harness


def state(name: str, display: str, offer: list[str]) -> PlannerState:
    return PlannerState(header=Header(stamp_ns=0), state=name, display=display, offer=offer)  # type: ignore[arg-type]


def test_directions_offer_the_three_arrows_and_stop_at_the_four_frequencies() -> None:
    stimuli = stimuli_for_state(state("directional_navigation", "directions", ["forward", "left", "right", "stop"]))
    assert [(s.target, s.kind, s.frequency_hz) for s in stimuli] == [
        ("forward", "direction", 6.0),
        ("left", "direction", 8.0),
        ("right", "direction", 9.0),
        ("stop", "stop", 10.0),
    ]


def test_objects_and_body_parts_offer_one_stimulus_each_and_stop() -> None:
    objects = stimuli_for_state(state("object_manipulation", "objects", ["can"]))
    assert [(s.id, s.kind) for s in objects] == [("can", "object"), ("stop", "stop")]
    parts = stimuli_for_state(state("body_parts", "body_parts", ["user_head", "user_forearm", "stop"]))
    assert [(s.id, s.kind, s.frequency_hz) for s in parts] == [
        ("user_head", "body_part", 6.0),
        ("user_forearm", "body_part", 8.0),
        ("stop", "stop", 10.0),
    ]


def test_stop_is_on_offer_in_every_display_even_with_nothing_else() -> None:
    for display in ("objects", "directions", "body_parts", "none"):
        assert stimuli_for_state(state("x", display, []))[-1].target == "stop"
    assert [s.id for s in stimuli_for_state(state("targeted_navigation", "none", ["user_head"]))] == ["stop"]


def test_more_targets_than_frequencies_keeps_the_first_three() -> None:
    stimuli = stimuli_for_state(state("object_manipulation", "objects", ["a", "b", "c", "d"]))
    assert [s.id for s in stimuli] == ["a", "b", "c", "stop"]
    assert len({s.frequency_hz for s in stimuli}) == 4


def test_set_id_changes_with_the_stimuli_not_with_the_state_name_or_a_moving_box() -> None:
    offer = PlannerOffer()
    assert offer.apply(state("object_manipulation", "objects", ["can"]))
    assert offer.set_id == 1
    assert not offer.apply(state("grasping", "objects", ["can"]))  # same stimuli: the same set
    offer.set_regions({"can": [10, 20, 30, 40]})
    assert offer.set_id == 1 and offer.stimuli[0].region == [10, 20, 30, 40]
    assert offer.apply(state("directional_navigation", "directions", []))
    assert offer.set_id == 2 and [s.id for s in offer.stimuli] == ["forward", "left", "right", "stop"]


def test_service_in_planner_mode_switches_on_planner_state_and_draws_over_detections() -> None:
    h = Harness(UiConfig(planner=True))
    h.thread.start()
    try:
        h.tick(0.2)
        assert [s.id for s in h.stimuli[-1].stimuli] == ["stop"]  # nothing from the planner yet: stop only
        h.publish("planner/state", state("object_manipulation", "objects", ["can"]))
        box = [300.0, 200.0, 40.0, 90.0]
        detection = Detection(
            object_id="can", kind="object", detector="textured", pose=Pose(), confidence=0.9, bbox=box
        )
        h.publish("vision/detections", Detections(header=Header(stamp_ns=h.now_ns), detections=[detection]))
        h.tick(0.2)
        time.sleep(0.05)
        latest = h.stimuli[-1]
        assert latest.set_id == 1
        assert [(s.id, s.region) for s in latest.stimuli] == [("can", box), ("stop", [])]
    finally:
        h.stop.set()
        h.thread.join(timeout=5)
