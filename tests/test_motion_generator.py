"""The generator's human signatures, tested so it cannot drift into minimum jerk."""

from __future__ import annotations

import numpy as np
import pytest

from services.motion import quaternions as Q
from services.motion.actions import ALL_ACTIONS, Action
from services.motion.demonstrations.demonstration import Demonstration
from services.motion.demonstrations.generator import generate_demonstrations
from services.motion.workspace_map import HUMAN_ARM_LENGTH_M, HUMAN_RIGHT_SHOULDER_M


@pytest.fixture(scope="module")
def demos() -> list[Demonstration]:
    return generate_demonstrations(8, seed=11)


def _speed(d: Demonstration) -> np.ndarray:
    return np.linalg.norm(np.gradient(d.wrist_m, axis=0), axis=1) * d.sample_rate_hz


def _onset_offset(d: Demonstration) -> tuple[int, int]:
    """Movement onset and end: the first and last samples above 5 % of the peak speed (the usual rule)."""
    above = np.nonzero(_speed(d) > 0.05 * _speed(d).max())[0]
    return int(above[0]), int(above[-1])


def _movement_end(d: Demonstration) -> int:
    return _onset_offset(d)[1]


def _peak_fraction(d: Demonstration) -> float:
    onset, end = _onset_offset(d)
    return float((np.argmax(_speed(d)) - onset) / (end - onset))


def test_speed_peaks_before_mid_movement(demos: list[Demonstration]) -> None:
    fractions = [_peak_fraction(d) for d in demos]
    assert max(fractions) < 0.5  # minimum jerk peaks at 0.5
    assert np.mean(fractions) < 0.45


def test_placing_decelerates_longer_and_moves_slower_than_giving(demos: list[Demonstration]) -> None:
    place = [d for d in demos if d.action.kind == "place"]
    give = [d for d in demos if d.action.kind == "give"]
    assert np.mean([_peak_fraction(d) for d in place]) < np.mean([_peak_fraction(d) for d in give]) - 0.03
    assert np.mean([_movement_end(d) for d in place]) > np.mean([_movement_end(d) for d in give])


def test_wrist_paths_are_curved(demos: list[Demonstration]) -> None:
    for d in demos:
        start, end = d.wrist_m[0], d.wrist_m[-1]
        chord = (end - start) / np.linalg.norm(end - start)
        offsets = d.wrist_m - start
        off_line = np.linalg.norm(offsets - np.outer(offsets @ chord, chord), axis=1)
        assert off_line.max() > 0.04 * np.linalg.norm(end - start)  # a straight line has 0


def test_hand_is_held_out_and_still_for_a_handover(demos: list[Demonstration]) -> None:
    for d in demos:
        if d.action.kind != "give":
            continue
        reach = np.linalg.norm(d.wrist_m[-1] - HUMAN_RIGHT_SHOULDER_M) / HUMAN_ARM_LENGTH_M
        assert reach > 0.7
        hold = int(0.25 * d.sample_rate_hz)
        assert np.max(_speed(d)[-hold:]) < 0.02  # m/s: held still for the last 0.25 s


def _t90(values: np.ndarray, dt: float) -> float:
    change = np.abs(values - values[0])
    return float(np.nonzero(change >= 0.9 * change[-1])[0][0] * dt)


def test_head_turns_to_the_goal_before_the_hand_arrives(demos: list[Demonstration]) -> None:
    for d in demos:
        if d.action.side == "centre":
            continue  # no yaw to speak of
        dt = 1.0 / d.sample_rate_hz
        neck_yaw = Q.to_euler_ypr(d.head_xyzw)[:, 0]
        wrist_path = np.linalg.norm(d.wrist_m - d.wrist_m[0], axis=1)
        if d.action.kind == "place":  # one gaze shift, object to spot: the neck arrives first
            assert _t90(neck_yaw, dt) < _t90(wrist_path, dt)
        else:  # gaze alternates face/hand: the neck first turns most of the way before the hand arrives
            most = np.nonzero(np.abs(neck_yaw - neck_yaw[0]) >= 0.7 * abs(neck_yaw[-1] - neck_yaw[0]))[0][0] * dt
            assert most < _t90(wrist_path, dt)


def test_head_takes_part_of_each_gaze_shift(demos: list[Demonstration]) -> None:
    for d in demos:
        if d.action.side != "centre":
            head_yaw_deg = np.rad2deg(np.abs(Q.to_euler_ypr(d.head_xyzw)[:, 0]).max())
            assert 3.0 < head_yaw_deg < 45.0  # the head turns, but less than the gaze (eyes do the rest)


def test_torso_yaw_grows_with_the_targets_eccentricity(demos: list[Demonstration]) -> None:
    from services.motion.scene_geometry import target_bearing_rad

    for kind in ("place", "give"):
        rows = []
        for side in ("left", "centre", "right"):
            action = Action(kind, side)  # type: ignore[arg-type]
            peaks = [np.abs(Q.to_euler_ypr(d.torso_xyzw)[:, 0]).max() for d in demos if d.action == action]
            rows.append((abs(target_bearing_rad(action)), float(np.mean(peaks))))
        rows.sort()
        assert rows[0][1] < rows[1][1] < rows[2][1]


def test_trials_vary_and_the_seed_fixes_them(demos: list[Demonstration]) -> None:
    same = [d for d in demos if d.action == ALL_ACTIONS[4]]
    durations = [d.duration_s for d in same]
    ends = np.array([d.wrist_m[-1] for d in same])
    assert np.std(durations) > 0.03 and np.all(np.std(ends, axis=0) > 0.003)
    assert len({tuple(f.target for f in d.fixations) for d in same}) > 1
    again = generate_demonstrations(8, seed=11)
    np.testing.assert_array_equal(again[4].wrist_m, demos[4].wrist_m)
    other = generate_demonstrations(8, seed=12)
    assert not np.array_equal(other[4].wrist_m, demos[4].wrist_m)


def test_gaze_sequences_follow_the_papers_chain(demos: list[Demonstration]) -> None:
    for d in demos:
        targets = [f.target for f in d.fixations]
        assert targets[0] == "object"
        if d.action.kind == "place":
            assert targets == ["object", "final"]
        else:
            assert set(targets) <= {"object", "face", "hand"} and len(targets) >= 2
