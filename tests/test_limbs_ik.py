"""The arm's damped-least-squares IK: its Jacobian against finite differences, convergence on
reachable targets, tracking of the mapped human wrist paths, and clear errors."""

from __future__ import annotations

import numpy as np
import pytest
from limb_fixtures import kinematics, planner

from services.limbs.arm_ik import WristIk
from services.motion.actions import Action
from sim.joints import HOME_POSTURE, LIMB_JOINTS

ARM = LIMB_JOINTS["right_arm"]
CHAIN = ARM + LIMB_JOINTS["torso"]


def _random_posture(ik: WristIk, rng: np.random.Generator) -> np.ndarray:
    lo, hi = ik.kinematics.limits(ik.joints)
    return lo + (hi - lo) * rng.uniform(0.2, 0.8, size=len(lo))


@pytest.mark.parametrize("joints", [ARM, CHAIN], ids=["arm", "arm+torso"])
def test_jacobian_matches_finite_differences(joints: tuple[str, ...]) -> None:
    kin = kinematics()
    kin.reset()
    ik = WristIk(kin, joints)
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = _random_posture(ik, rng)
        jac = ik.jacobian(q)
        h = 1e-6
        numeric = np.column_stack([(ik.position(q + h * e) - ik.position(q - h * e)) / (2 * h) for e in np.eye(len(q))])
        assert jac.shape == (3, len(joints))
        np.testing.assert_allclose(jac, numeric, atol=1e-7)


def test_ik_converges_on_reachable_targets() -> None:
    kin = kinematics()
    kin.reset()
    ik = WristIk(kin, ARM, max_iterations=200)
    rng = np.random.default_rng(11)
    home = np.array([HOME_POSTURE.get(j, 0.0) for j in ARM])
    for _ in range(5):
        target = ik.position(_random_posture(ik, rng))  # reachable by construction
        result = ik.solve(target, home)
        assert result.error_m < 1e-4, f"IK left {1e3 * result.error_m:.2f} mm"
        np.testing.assert_allclose(ik.position(result.q_rad), target, atol=1e-4)
        lo, hi = kin.limits(ARM)
        assert np.all(result.q_rad >= lo - 1e-12) and np.all(result.q_rad <= hi + 1e-12)


def test_ik_tracks_the_mapped_human_paths_within_a_millimetre() -> None:
    """Where the mapped path is within the arm's reach (all but place left, whose path passes
    5-7.5 mm beyond it with the human model's torso), the per-sample IK of the human-like plan
    follows the mapped wrist path to 1 mm, its first sample included; the baseline's chain (with
    the torso) follows its straight path to 1 mm on all six."""
    p = planner()
    for key in ("place_centre", "place_right", "give_left", "give_centre", "give_right"):
        plan = p.plan(Action.from_key(key), "human_like")
        assert plan.ik_error_m.max() < 1e-3, f"{key}: {1e3 * plan.ik_error_m.max():.2f} mm"
    for key in ("place_left", "place_centre", "place_right", "give_left", "give_centre", "give_right"):
        plan = p.plan(Action.from_key(key), "minimum_jerk")
        assert plan.ik_error_m.max() < 1e-3, f"{key} baseline: {1e3 * plan.ik_error_m.max():.2f} mm"


def test_ik_refuses_bad_targets_and_chains() -> None:
    kin = kinematics()
    with pytest.raises(ValueError, match="at least one joint"):
        WristIk(kin, ())
    ik = WristIk(kin, ARM)
    with pytest.raises(ValueError, match=r"finite point \(3,\)"):
        ik.solve(np.array([np.nan, 0.0, 0.0]), np.zeros(7))
    with pytest.raises(ValueError, match=r"shape \(n, 3\)"):
        ik.track(np.zeros((4, 2)), np.zeros(7))


def test_a_limbs_plan_is_its_part_of_the_whole_plan() -> None:
    """Each process computes only its limb's part; the parts equal the whole plan's."""
    p = planner()
    action = Action("give", "left")
    for style in ("human_like", "minimum_jerk"):
        whole = p.plan(action, style)
        for limb in ("head", "torso", "right_arm"):
            part = p.plan(action, style, limb=limb)
            np.testing.assert_array_equal(part.joints_rad[limb], whole.joints_rad[limb])
        np.testing.assert_array_equal(p.plan(action, style, limb="eyes").gaze_points_m, whole.gaze_points_m)
        assert "right_arm" not in p.plan(action, style, limb="head").joints_rad
