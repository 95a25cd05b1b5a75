"""Directional navigation (seed 001, eq. 3), the velocity bounds (eq. 2) and the walking-step gate."""

from __future__ import annotations

import math

import numpy as np
import pytest

from services.planner.commands import BaseCommand, VelocityLimits, clamp
from services.planner.directional import DIRECTIONAL_V_MPS, DIRECTIONAL_W_RPS, directional_command
from services.planner.geometry import Pose2D, wrap_angle
from services.planner.step_gate import StepGate


def test_the_four_directional_commands_are_the_papers() -> None:
    assert directional_command("forward") == BaseCommand(0.1, 0.0)
    assert directional_command("left") == BaseCommand(0.0, 0.15)
    assert directional_command("right") == BaseCommand(0.0, -0.15)
    assert directional_command("stop") == BaseCommand(0.0, 0.0)
    assert (DIRECTIONAL_V_MPS, DIRECTIONAL_W_RPS) == (0.1, 0.15)


def test_an_unknown_direction_is_refused_with_the_choices() -> None:
    with pytest.raises(ValueError, match=r"'back'.*forward.*stop"):
        directional_command("back")  # type: ignore[arg-type]


def test_clamp_keeps_every_command_in_the_bounds() -> None:
    rng = np.random.default_rng(12)
    limits = VelocityLimits()
    for v, w in rng.uniform(-2.0, 2.0, size=(500, 2)):
        cmd = clamp(BaseCommand(float(v), float(w)), limits)
        assert 0.0 <= cmd.v_mps <= 0.1
        assert -0.15 <= cmd.w_rps <= 0.15
        if 0 <= v <= 0.1 and abs(w) <= 0.15:
            assert cmd == BaseCommand(float(v), float(w))


def test_bad_limits_and_non_finite_commands_are_refused() -> None:
    with pytest.raises(ValueError, match="velocity limits"):
        VelocityLimits(max_linear_mps=0.0)
    with pytest.raises(ValueError, match="finite"):
        BaseCommand(math.nan, 0.0)


def test_pose_compose_inverse_and_relative_round_trip() -> None:
    rng = np.random.default_rng(3)
    for x, y, t, x2, y2, t2 in rng.uniform(-3, 3, size=(50, 6)):
        a, b = Pose2D(float(x), float(y), float(t)), Pose2D(float(x2), float(y2), float(t2))
        back = a.compose(b.relative_to(a))
        assert back.x == pytest.approx(b.x) and back.y == pytest.approx(b.y)
        assert wrap_angle(back.theta - b.theta) == pytest.approx(0.0, abs=1e-12)
        ident = a.compose(a.inverse())
        assert abs(ident.x) < 1e-12 and abs(ident.y) < 1e-12 and abs(ident.theta) < 1e-12
    assert wrap_angle(math.pi) == pytest.approx(-math.pi)
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)


def test_a_command_waits_for_the_end_of_the_step() -> None:
    gate = StepGate(period_s=0.7)
    forward = directional_command("forward")
    assert gate.request(forward, now_s=0.3) == pytest.approx(0.7)
    assert gate.current(0.3).is_stop
    assert gate.current(0.69).is_stop
    assert gate.current(0.7) == forward
    assert gate.current(5.0) == forward


def test_a_request_on_a_boundary_takes_effect_at_once() -> None:
    gate = StepGate(period_s=0.7)
    left = directional_command("left")
    assert gate.request(left, now_s=1.4) == pytest.approx(1.4)
    assert gate.current(1.4) == left


def test_the_latest_request_of_a_step_wins() -> None:
    gate = StepGate(period_s=0.7)
    gate.request(directional_command("left"), 0.1)
    gate.request(directional_command("right"), 0.5)
    assert gate.current(0.7) == directional_command("right")


@pytest.mark.parametrize("request_at_s", [0.0001, 0.35, 0.6999, 2.1 + 0.05, 10.0])
def test_stop_halts_the_base_within_one_step(request_at_s: float) -> None:
    gate = StepGate(period_s=0.7, initial=directional_command("forward"))
    effective = gate.request(directional_command("stop"), request_at_s)
    assert 0.0 <= effective - request_at_s <= 0.7 + 1e-9
    assert gate.current(request_at_s + 0.7).is_stop


def test_force_halts_at_once_and_time_may_not_go_back() -> None:
    gate = StepGate(initial=directional_command("forward"))
    gate.request(directional_command("left"), 0.2)
    gate.force(BaseCommand(0.0, 0.0), 0.3)
    assert gate.current(0.3).is_stop and gate.pending is None
    assert gate.current(0.8).is_stop
    with pytest.raises(ValueError, match="backwards"):
        gate.current(0.1)
    with pytest.raises(ValueError, match="period"):
        StepGate(period_s=0.0)
