"""The simulated user who wants something: what it attends for its goal, how it steers, its mistakes."""

from __future__ import annotations

import math

import pytest

from schemas.base import Header
from schemas.bci import Intent, Stimulus, StimulusSet
from services.user.config import UserConfig
from services.user.gaze import GazeShift
from services.user.goal import GoalError, GoalParams, GoalUser, RoomView, wanted_direction

FREQ = {"forward": 6.0, "left": 8.0, "right": 9.0, "stop": 10.0}


def directions(set_id: int = 1) -> StimulusSet:
    stimuli = [
        Stimulus(id=d, frequency_hz=f, kind="stop" if d == "stop" else "direction", target=d) for d, f in FREQ.items()
    ]
    return StimulusSet(header=Header(stamp_ns=0), set_id=set_id, stimuli=stimuli)


def objects(targets: list[str], set_id: int = 1) -> StimulusSet:
    stimuli = [
        Stimulus(id=t, frequency_hz=f, kind="object", target=t) for t, f in zip(targets, (6.0, 8.0), strict=False)
    ]
    stop = Stimulus(id="stop", frequency_hz=10.0, kind="stop", target="stop")
    return StimulusSet(header=Header(stamp_ns=0), set_id=set_id, stimuli=[*stimuli, stop])


def intent(offer: StimulusSet, target: str) -> Intent:
    s = next(s for s in offer.stimuli if s.target == target)
    return Intent(header=Header(stamp_ns=0), set_id=offer.set_id, stimulus_id=s.id, frequency_hz=s.frequency_hz,
                  kind=s.kind, target=s.target, confidence=1.0)  # fmt: skip


def run(user: GoalUser, offer: StimulusSet, view: RoomView | None, t0: float, t1: float) -> list[tuple[float, str]]:
    seen = []
    t = t0
    while t < t1:
        gaze = user.update(t, offer, view)
        seen.append((t, gaze.stimulus.id if gaze.stimulus else ""))
        t = round(t + 0.01, 6)
    return seen


def user(goal: str = "drink", **params: float) -> GoalUser:
    return GoalUser(goal, GazeShift(0.5, 0.0, 0.5, 0.5, seed=0), GoalParams(**params), seed=3)  # type: ignore[arg-type]


def test_drink_user_attends_the_can_until_the_decoder_selects_it_then_not_again() -> None:
    u, offer = user(), objects(["can"])
    seen = run(u, offer, None, 0.0, 2.0)
    assert seen[0][1] == "" and seen[-1][1] == "can"  # a gaze shift first, then the can
    assert min(t for t, s in seen if s == "can") == pytest.approx(0.5, abs=0.011)
    u.on_intent(intent(offer, "can"), 2.0)
    later = run(u, offer, None, 2.0, 6.0)
    assert later[-1][1] == "" and u.selections[0].selected_s == 2.0
    assert len(u.selections) == 1  # the can is selected in this set: nothing more to want


def test_body_part_of_the_goal_wins_over_steering() -> None:
    u = user("raise-arm")
    offer = objects(["user_head", "user_forearm"])
    assert run(u, offer, RoomView((0, 0), 0.0, (3, 3)), 0.0, 1.0)[-1][1] == "user_forearm"


@pytest.mark.parametrize(
    ("user_xy", "in_force", "expected"),
    [
        ((3.0, 0.0), "stop", "forward"),
        ((0.0, 3.0), "forward", "left"),
        ((0.0, -3.0), "forward", "right"),
        ((3.0, 3 * math.tan(math.radians(25))), "forward", "forward"),  # 25° off: within the turn hysteresis
        ((3.0, 3 * math.tan(math.radians(25))), "left", "left"),  # turning: keep turning until 22°
        ((3.0, 3 * math.tan(math.radians(20))), "left", "forward"),
        ((1.0, 0.5), "forward", "stop"),  # closer than 1.3 m
        ((1.0, 0.5), "stop", "left"),  # close and stopped, directions still offered: turn to be seen
        ((1.0, 0.5), "left", "left"),  # ... until it faces the user
        ((1.0, 0.1), "left", "stop"),
    ],
)
def test_wanted_direction_steers_towards_the_user_with_hysteresis(
    user_xy: tuple[float, float], in_force: str, expected: str
) -> None:
    assert wanted_direction(RoomView((0.0, 0.0), 0.0, user_xy), in_force, GoalParams()) == expected


def test_steering_selects_only_what_changes_the_command_in_force() -> None:
    u, offer = user(), directions()
    view = RoomView((0.0, 0.0), 0.0, (0.0, 3.0))  # the user is to the robot's left
    assert run(u, offer, view, 0.0, 1.0)[-1][1] == "left"
    u.on_intent(intent(offer, "left"), 1.0)
    assert u.in_force == "left"
    after = run(u, offer, view, 1.0, 3.0)
    assert all(s == "" for t, s in after if t > 1.0 + 0.3)  # after the reaction, left is in force: nothing to select
    ahead = RoomView((0.0, 0.0), math.pi / 2, (0.0, 3.0))
    assert run(u, offer, ahead, 3.0, 4.0)[-1][1] == "forward"


def test_a_wrong_fixation_looks_at_another_stimulus_first() -> None:
    u, offer = user(wrong_rate=1.0, wrong_fixation_s=1.0), objects(["can"])
    seen = run(u, offer, None, 0.0, 3.0)
    assert seen[0][1] == "stop" and seen[-1][1] == "can"
    assert u.selections[0].mistake == "wrong:stop"
    assert u.selections[0].gaze_arrival_s == pytest.approx(2.0, abs=0.011)  # 0.5 + 1.0 wrong + 0.5 shift


def test_a_late_fixation_arrives_late_s_later() -> None:
    u, offer = user(late_rate=1.0, late_s=2.0), objects(["can"])
    run(u, offer, None, 0.0, 3.0)
    assert u.selections[0].mistake == "late"
    assert u.selections[0].gaze_arrival_s == pytest.approx(2.5, abs=0.011)


def test_mistakes_are_seeded() -> None:
    def mistakes(seed: int) -> list[str]:
        u = GoalUser("drink", GazeShift(seed=seed), GoalParams(late_rate=0.3, wrong_rate=0.3), seed=seed)
        out = []
        for k in range(30):
            offer = objects(["can"], set_id=k + 1)
            run(u, offer, None, 10.0 * k, 10.0 * k + 0.02)
            out.append(u.selections[-1].mistake)
        return out

    assert mistakes(5) == mistakes(5)
    assert mistakes(5) != mistakes(6)
    assert 0 < sum(m != "" for m in mistakes(5)) < 30


def test_an_unknown_goal_is_refused_naming_the_choices() -> None:
    with pytest.raises(GoalError, match="drink"):
        user("dance")
    with pytest.raises(ValueError, match="raise-arm"):
        UserConfig(goal="dance")


def test_the_user_brings_the_robot_in_front_of_itself_then_turns_it_to_face_it() -> None:
    params = GoalParams()
    facing_down = -math.pi / 2  # the user at (2, 2) faces -y: its front spot is (2, 0.4)
    far = RoomView((0.0, 0.4), 0.0, (2.0, 2.0), facing_down)
    assert wanted_direction(far, "stop", params) == "forward"  # the spot is straight ahead, not the user
    there = RoomView((2.0, 0.45), 0.0, (2.0, 2.0), facing_down)
    assert wanted_direction(there, "forward", params) == "left"  # at the spot: turn to face the user
    facing = RoomView((2.0, 0.45), math.pi / 2, (2.0, 2.0), facing_down)
    assert wanted_direction(facing, "left", params) == "stop"
