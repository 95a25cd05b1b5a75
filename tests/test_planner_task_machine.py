"""The task state machine (seed 001, IV-C and V): one test per transition, the display of each
state, stop in every state, every failure safe and explained."""

from __future__ import annotations

import pytest

from services.planner.task_machine import FAILURE_REASONS, Action, TaskMachine

DIRECTIONS = ("forward", "left", "right", "stop")


def drink_at(state: str) -> TaskMachine:
    """A drink task driven to ``state`` by the events of a successful run."""
    m = TaskMachine("drink")
    steps = [
        ("object_manipulation", lambda: m.start()),
        ("grasping", lambda: m.on_intent("can")),
        ("directional_navigation", m.on_grasp_closed),
        ("body_parts", m.on_marker_seen),
        ("targeted_navigation", lambda: m.on_intent("user_head")),
        ("giving", m.on_navigation_done),
        ("done", m.on_motion_done),
    ]
    for reached, event in steps:
        event()
        assert m.state == reached
        if reached == state:
            return m
    raise AssertionError(f"drink never reaches {state}")


def raise_arm_at(state: str, now_s: float = 0.0) -> TaskMachine:
    m = TaskMachine("raise_arm")
    steps = [
        ("directional_navigation", lambda: m.start(now_s)),
        ("body_parts", m.on_marker_seen),
        ("targeted_navigation", lambda: m.on_intent("user_forearm")),
        ("touching", m.on_navigation_done),
        ("closing", m.on_touch),
        ("lifting", m.on_grasp_closed),
        ("holding", m.on_motion_done),
    ]
    for reached, event in steps:
        event()
        assert m.state == reached
        if reached == state:
            return m
    raise AssertionError(f"raise-arm never reaches {state}")


DRINK_STATES = [
    "object_manipulation", "grasping", "directional_navigation", "body_parts", "targeted_navigation", "giving",
]  # fmt: skip
RAISE_STATES = [
    "directional_navigation",
    "body_parts",
    "targeted_navigation",
    "touching",
    "closing",
    "lifting",
    "holding",
]


# --- drink, one transition each ---------------------------------------------------------------
def test_drink_starts_offering_the_recognised_objects() -> None:
    t = TaskMachine("drink", objects=("can",)).start()
    assert (t.state, t.display, t.offer) == ("object_manipulation", "objects", ("can", "stop"))
    assert t.action == Action("none")


def test_objects_seen_update_the_stimuli_on_offer() -> None:
    m = drink_at("object_manipulation")
    m.on_objects_seen(("can", "cup", "can"))
    assert m.offer() == ("can", "cup", "stop")


def test_selecting_the_can_grasps_it() -> None:
    t = drink_at("object_manipulation").on_intent("can")
    assert (t.state, t.display, t.offer) == ("grasping", "none", ("stop",))
    assert t.action == Action("grasp", object_id="can")


def test_a_closed_grasp_switches_to_directional_navigation() -> None:
    m = drink_at("grasping")
    t = m.on_grasp_closed()
    assert (t.state, t.display, t.offer) == ("directional_navigation", "directions", DIRECTIONS)
    assert t.action == Action("navigate_directional", direction="stop")
    assert m.held_object == "can"


@pytest.mark.parametrize("direction", ["forward", "left", "right"])
def test_a_direction_drives_the_base(direction: str) -> None:
    t = drink_at("directional_navigation").on_intent(direction)
    assert t.state == "directional_navigation"
    assert t.action == Action("navigate_directional", direction=direction)


def test_stop_in_directional_navigation_is_the_zero_command() -> None:
    t = drink_at("directional_navigation").on_intent("stop")
    assert t.state == "directional_navigation" and t.reason == ""
    assert t.action == Action("navigate_directional", direction="stop")


def test_the_marker_switches_the_display_to_body_parts() -> None:
    t = drink_at("directional_navigation").on_marker_seen()
    assert (t.state, t.display, t.offer) == ("body_parts", "body_parts", ("user_head", "stop"))
    assert t.action == Action("navigate_directional", direction="stop")


def test_selecting_the_head_starts_targeted_navigation() -> None:
    t = drink_at("body_parts").on_intent("user_head")
    assert (t.state, t.target, t.display) == ("targeted_navigation", "user_head", "none")
    assert t.action == Action("navigate_targeted", target="user_head")


def test_arriving_at_the_head_gives_the_can() -> None:
    t = drink_at("targeted_navigation").on_navigation_done()
    assert t.state == "giving"
    assert t.action == Action("give", target="user_head", object_id="can")


def test_the_finished_give_ends_the_drink() -> None:
    t = drink_at("giving").on_motion_done()
    assert (t.state, t.display, t.reason) == ("done", "none", "")


# --- raise-arm, one transition each -------------------------------------------------------------
def test_raise_arm_starts_in_directional_navigation() -> None:
    t = TaskMachine("raise_arm").start()
    assert (t.state, t.display, t.offer) == ("directional_navigation", "directions", DIRECTIONS)


def test_with_an_empty_hand_the_forearm_is_on_offer() -> None:
    t = raise_arm_at("directional_navigation").on_marker_seen()
    assert t.offer == ("user_forearm", "stop")


def test_arriving_at_the_forearm_touches_it() -> None:
    t = raise_arm_at("targeted_navigation").on_navigation_done()
    assert t.state == "touching" and t.action == Action("touch", target="user_forearm")


def test_the_touch_closes_the_gripper() -> None:
    t = raise_arm_at("touching").on_touch()
    assert t.state == "closing" and t.action == Action("close_gripper", target="user_forearm")


def test_the_closed_gripper_lifts_the_arm() -> None:
    t = raise_arm_at("closing").on_grasp_closed()
    assert t.state == "lifting" and t.action == Action("lift", target="user_forearm")


def test_the_lifted_arm_is_held_for_five_seconds() -> None:
    t = raise_arm_at("lifting").on_motion_done()
    assert t.state == "holding" and t.action == Action("hold", target="user_forearm", duration_s=5.0)


def test_after_the_hold_the_arm_is_lowered() -> None:
    m = raise_arm_at("holding", now_s=10.0)
    assert m.on_tick(14.9).state == "holding"
    t = m.on_tick(15.0)
    assert t.state == "lowering" and t.action == Action("lower", target="user_forearm")


def test_after_lowering_the_hand_returns_to_the_first_waypoint() -> None:
    m = raise_arm_at("holding")
    m.on_tick(5.0)
    t = m.on_motion_done()
    assert t.state == "returning" and t.action == Action("return", target="user_forearm")
    assert m.on_motion_done().state == "done"


# --- stop, wrong and missing commands, failures ---------------------------------------------------
@pytest.mark.parametrize("state", [s for s in DRINK_STATES if s != "directional_navigation"] + RAISE_STATES[3:])
def test_stop_halts_the_robot_in_every_other_state(state: str) -> None:
    m = drink_at(state) if state in DRINK_STATES else raise_arm_at(state)
    t = m.on_intent("stop")
    assert (t.state, t.reason) == ("halted", "stop_selected")
    assert t.action == Action("halt", reason="stop_selected")
    assert "stop" in t.offer


def test_stop_is_on_offer_in_every_state() -> None:
    for state in DRINK_STATES:
        assert "stop" in drink_at(state).offer()
    for state in RAISE_STATES:
        assert "stop" in raise_arm_at(state).offer()


def test_from_halted_a_direction_drives_on() -> None:
    m = drink_at("targeted_navigation")
    m.on_stop()
    t = m.on_intent("left")
    assert (t.state, t.reason) == ("directional_navigation", "")
    assert t.action == Action("navigate_directional", direction="left")


def test_a_selection_not_on_offer_is_ignored_and_counted() -> None:
    m = drink_at("body_parts")
    t = m.on_intent("user_forearm")
    assert (t.state, t.changed, t.action) == ("body_parts", False, Action("none"))
    assert "not on offer" in t.detail and m.wrong_selections == 1


def test_wrong_selections_in_a_row_fail_with_bci_wrong_command() -> None:
    m = drink_at("body_parts")
    m.on_intent("user_forearm")
    m.on_intent("user_head")  # a valid one resets the run of wrong ones
    assert m.state == "targeted_navigation"
    m.on_stop()  # halted: directions on offer
    assert m.on_intent("can").state == "halted"
    assert m.on_intent("user_head").state == "halted"
    t = m.on_intent("cup")
    assert (t.state, t.reason) == ("failed", "bci_wrong_command")
    assert t.action == Action("halt", reason="bci_wrong_command")


def test_no_valid_selection_for_the_timeout_fails_with_bci_timeout() -> None:
    m = TaskMachine("drink", selection_timeout_s=20.0)
    m.start(0.0)
    m.on_intent("cup")  # wrong: not on offer, does not restart the clock
    assert m.on_tick(20.0).state == "object_manipulation"
    t = m.on_tick(20.5)
    assert (t.state, t.reason) == ("failed", "bci_timeout")
    assert t.action == Action("halt", reason="bci_timeout")


def test_a_valid_direction_restarts_the_selection_timeout() -> None:
    m = TaskMachine("raise_arm", selection_timeout_s=10.0)
    m.start(0.0)
    m.on_tick(8.0)
    m.on_intent("forward")
    assert m.on_tick(17.0).state == "directional_navigation"
    assert m.on_tick(18.5).reason == "bci_timeout"


@pytest.mark.parametrize("state", ["grasping", "giving"])
def test_losing_the_detection_during_an_interaction_fails_safely(state: str) -> None:
    t = drink_at(state).on_detection_lost()
    assert (t.state, t.reason, t.action) == ("failed", "detection_lost", Action("halt", reason="detection_lost"))


def test_losing_the_detection_during_targeted_navigation_goes_on_from_the_map() -> None:
    t = drink_at("targeted_navigation").on_detection_lost()
    assert (t.state, t.changed) == ("targeted_navigation", False)


@pytest.mark.parametrize("reason", FAILURE_REASONS)
def test_every_failure_halts_and_says_why(reason: str) -> None:
    t = raise_arm_at("lifting").on_failure(reason)
    assert (t.state, t.reason, t.display) == ("failed", reason, "none")
    assert t.action == Action("halt", reason=reason)
    assert t.planner_state_fields()["reason"] == reason


def test_an_unknown_failure_reason_is_refused_with_the_choices() -> None:
    with pytest.raises(ValueError, match=r"unknown failure reason 'oops'.*grasp_slipped"):
        drink_at("grasping").on_failure("oops")


def test_an_event_out_of_place_changes_nothing() -> None:
    m = drink_at("directional_navigation")
    for event in (m.on_touch, m.on_navigation_done, m.on_motion_done):
        t = event()
        assert (t.state, t.changed, t.action.kind) == ("directional_navigation", False, "none")
    assert "ignored" in t.detail


def test_planner_state_fields_fill_the_schema() -> None:
    from schemas.base import Header
    from schemas.planner import PlannerState

    fields = drink_at("body_parts").snapshot().planner_state_fields()
    state = PlannerState(header=Header(stamp_ns=0, frame_id="map", seq=0), **fields)  # type: ignore[arg-type]
    assert state.display == "body_parts" and state.offer == ["user_head", "stop"]


@pytest.mark.parametrize("state", DRINK_STATES)
def test_a_stop_selection_halts_a_walking_base_within_one_step_in_every_state(state: str) -> None:
    from services.planner.commands import STOP, BaseCommand
    from services.planner.step_gate import StepGate

    m = drink_at(state)
    gate = StepGate(period_s=0.7, initial=BaseCommand(0.1, 0.0))  # walking when stop is selected
    action = m.on_intent("stop").action
    assert action.kind in ("halt", "navigate_directional")
    assert action.kind == "halt" or action.direction == "stop"
    gate.request(STOP, now_s=3.01)
    assert gate.current(3.01 + 0.7).is_stop
