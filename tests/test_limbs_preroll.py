"""The lead-in before a goal's start leaves the held posture at rest and arrives at the plan's first
sample moving as the plan does (velocity and acceleration), so the commands are continuous across the start."""

from __future__ import annotations

import numpy as np
import pytest

from services.limbs.preroll import SETTLE_S, lead_in, lead_out, settled_lead_in, start_derivatives

DT = 0.005


def _reference() -> np.ndarray:
    t = np.arange(200)[:, None] * DT
    return np.hstack([0.3 + 0.2 * t + 0.5 * t**2, -0.1 - 0.4 * t + 0.1 * np.sin(3 * t)])


def test_the_lead_in_leaves_at_rest_and_joins_the_reference_with_its_velocity_and_acceleration() -> None:
    ref, held = _reference(), np.array([-0.2, 0.4])
    pre = lead_in(held, ref, 100, DT)
    path = np.vstack([pre, ref])
    np.testing.assert_allclose(pre[0], held)
    v = np.gradient(path, DT, axis=0)
    assert np.abs(v[0]).max() < 1e-3 and np.abs(v[1]).max() < 0.05  # leaves at rest
    np.testing.assert_allclose(v[100], v[103], atol=0.02)  # no velocity step at the start
    v0, a0 = start_derivatives(ref, DT)
    np.testing.assert_allclose(v0, [0.2, -0.4 + 0.3], atol=1e-4)
    np.testing.assert_allclose(a0, [1.0, 0.0], atol=1e-2)


def test_the_lead_in_refuses_what_it_cannot_build() -> None:
    with pytest.raises(ValueError, match="at least one sample"):
        lead_in(np.zeros(2), _reference(), 0, DT)
    with pytest.raises(ValueError, match=r"n >= 4"):
        start_derivatives(np.zeros((3, 2)), DT)


def test_the_lead_out_leaves_the_reference_moving_as_it_ends_and_comes_to_rest() -> None:
    ref = _reference()
    after = lead_out(ref, 60, DT)
    path = np.vstack([ref, after])
    v = np.gradient(path, DT, axis=0)
    np.testing.assert_allclose(v[len(ref) - 2], v[len(ref) + 1], atol=0.02)  # no velocity step at the end
    assert np.abs(v[-1]).max() < 1e-2 and np.abs(after[-1] - after[-2]).max() < 1e-5  # at rest
    with pytest.raises(ValueError, match="at least one sample"):
        lead_out(ref, 0, DT)


def test_a_long_lead_in_comes_to_rest_near_the_start_then_joins_the_plan() -> None:
    ref, held = _reference(), np.array([-0.2, 0.4])
    settle = round(SETTLE_S / DT)
    pre = settled_lead_in(held, ref, 250, DT)
    path = np.vstack([pre, ref])
    v = np.gradient(path, DT, axis=0)
    assert np.abs(v[250 - settle]).max() < 1e-2  # the move from the held posture is over
    assert np.abs(path[250 - settle] - ref[0]).max() < 0.05  # and ended near the plan's first sample
    np.testing.assert_allclose(v[250], v[253], atol=0.02)  # no velocity step at the start
    np.testing.assert_allclose(settled_lead_in(held, ref, 2 * settle - 1, DT), lead_in(held, ref, 2 * settle - 1, DT))
