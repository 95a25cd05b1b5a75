"""Pure pieces of the sim service: command checks, pacing, odometry, schedules, textures."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from services.sim.commands import ANGULAR_LIMITS_RADPS, check_joint_command, clamp_base_velocity
from services.sim.frames import planar_odometry
from services.sim.pacing import Pacer
from sim import layout as L
from sim.joints import ALL_JOINTS, GROUP_OF_JOINT, LIMB_JOINTS
from sim.textures import ARUCO_DICTIONARY, HMD_MARKER_ID, aruco_marker_image

LIMITS = {name: (-1.0, 1.0) for name in ALL_JOINTS}


def test_joint_groups_partition_the_joints() -> None:
    assert len(ALL_JOINTS) == len(set(ALL_JOINTS)) == sum(len(v) for v in LIMB_JOINTS.values())
    assert all(name in LIMB_JOINTS[GROUP_OF_JOINT[name]] for name in ALL_JOINTS)


def test_valid_command_passes_unchanged() -> None:
    checked = check_joint_command("head", ["neck_yaw"], [0.2], LIMITS)
    assert checked.accepted and checked.targets == {"neck_yaw": 0.2} and not checked.clamped


def test_joint_of_another_group_rejects_the_whole_command() -> None:
    checked = check_joint_command("head", ["neck_yaw", "r_elbow"], [0.2, 0.3], LIMITS)
    assert not checked.accepted and "r_elbow" in checked.rejected and not checked.targets
    assert "neck_pitch" in checked.rejected  # the message lists the valid joints


@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_non_finite_target_is_rejected(bad: float) -> None:
    checked = check_joint_command("eyes", ["eyes_tilt", "eyes_version"], [0.1, bad], LIMITS)
    assert not checked.accepted and "eyes_version" in checked.rejected


def test_out_of_range_target_is_clamped_with_a_reason() -> None:
    checked = check_joint_command("torso", ["torso_yaw", "torso_pitch"], [3.0, -0.5], LIMITS)
    assert checked.targets == {"torso_yaw": 1.0, "torso_pitch": -0.5}
    assert len(checked.clamped) == 1 and "torso_yaw" in checked.clamped[0]


def test_unknown_group_is_rejected() -> None:
    assert "choose one of" in check_joint_command("tail", ["x"], [0.0], LIMITS).rejected


def test_base_velocity_is_clamped_to_the_seed_limits() -> None:
    v, w, reasons = clamp_base_velocity(0.5, -1.0)
    assert (v, w) == (0.1, ANGULAR_LIMITS_RADPS[0]) and len(reasons) == 2
    v, w, reasons = clamp_base_velocity(-0.05, 0.1)
    assert (v, w) == (0.0, 0.1) and len(reasons) == 1  # no reversing
    v, w, reasons = clamp_base_velocity(float("nan"), 0.0)
    assert v == 0.0 and "not finite" in reasons[0]


def test_pacer_keeps_sim_time_at_rtf_times_wall_time() -> None:
    wall = [0.0]
    slept: list[float] = []

    def sleep(dt: float) -> None:
        slept.append(dt)
        wall[0] += dt

    pacer = Pacer(2.0, clock=lambda: wall[0], sleep=sleep)
    for k in range(101):
        pacer.wait(k * 0.01)  # 1 s of sim time
    assert wall[0] == pytest.approx(0.5)
    assert Pacer(0.0, clock=lambda: 0.0, sleep=lambda _: pytest.fail("slept")).wait(5.0) is None


def test_pacer_does_not_burst_to_catch_up() -> None:
    wall = [0.0]
    pacer = Pacer(1.0, max_lag_s=0.1, clock=lambda: wall[0], sleep=lambda dt: wall.__setitem__(0, wall[0] + dt))
    pacer.wait(0.0)
    wall[0] = 5.0  # a 5 s stall
    pacer.wait(0.01)
    before = wall[0]
    pacer.wait(0.5)  # due 0.49 s after the stall, minus the allowed 0.1 s of lag
    assert wall[0] - before == pytest.approx(0.39, abs=1e-9)


def test_answer_window_holds_back_one_wake_up_and_keeps_the_schedule() -> None:
    wall = [0.0]
    pacer = Pacer(1.0, clock=lambda: wall[0], sleep=lambda dt: wall.__setitem__(0, wall[0] + dt))
    assert pacer.wait(0.0) is None  # starts the schedule
    wall[0] = 0.0049  # the state for 5 ms went out 4.9 ms late: 0.1 ms left before its deadline
    assert pacer.wait(0.005, not_before=0.0049 + 0.0025) == pytest.approx(0.0074)
    assert wall[0] == pytest.approx(0.0074)  # its answers got 2.5 ms, not 0.1 ms
    assert pacer.wait(0.010, not_before=0.0074 + 0.0025) == pytest.approx(0.010)  # the next deadline stands
    wall[0] = 0.0151
    assert pacer.wait(0.015, not_before=0.0151) is None  # late and nothing to hold back: no sleep


def test_a_loop_behind_its_schedule_is_not_held_back() -> None:
    wall = [0.0]
    pacer = Pacer(1.0, max_hold_s=0.0025, clock=lambda: wall[0], sleep=lambda dt: wall.__setitem__(0, wall[0] + dt))
    pacer.wait(0.0)
    wall[0] = 0.009  # the state for 5 ms went out 4 ms after its deadline: overloaded
    assert pacer.wait(0.005, not_before=0.009 + 0.0025) is None  # 6.5 ms past the deadline: no hold
    assert wall[0] == pytest.approx(0.009)
    wall[0] = 0.0096
    assert pacer.wait(0.010, not_before=0.0096 + 0.0025) == pytest.approx(0.0121)  # 2.1 ms past: held


def test_planar_odometry_is_expressed_in_the_start_frame() -> None:
    pose = planar_odometry(np.pi / 2, dx=0.0, dy=0.3, dyaw=0.2)  # facing +y, moved 0.3 m along +y
    assert np.allclose(pose.position, [0.3, 0.0, 0.0])
    assert np.allclose(pose.quaternion, [0.0, 0.0, np.sin(0.1), np.cos(0.1)])


def test_marker_texture_decodes_to_its_id() -> None:
    image = aruco_marker_image()
    detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, ARUCO_DICTIONARY)))
    _, ids, _ = detector.detectMarkers(cv2.cvtColor(image, cv2.COLOR_RGB2GRAY))
    assert ids is not None and ids.ravel().tolist() == [HMD_MARKER_ID]


def test_placing_spots_lie_within_reach_left_to_right() -> None:
    spots = [L.placing_spot(name) for name in ("P1", "P2", "P3")]
    ys = [y for _, y, _ in spots]
    assert ys[0] > ys[1] > ys[2]  # P1 on the actor's left
    for x, y, _ in spots:
        assert np.hypot(x - L.ACTOR_STANCE.x, y - L.ACTOR_STANCE.y) == pytest.approx(L.PLACING_REACH)
    seats = [L.partner_seat(name) for name in ("S1", "S2", "S3")]
    assert seats[0].y > seats[1].y > seats[2].y
