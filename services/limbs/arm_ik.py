"""Damped-least-squares inverse kinematics of the wrist position on the MuJoCo model.

Own implementation rather than mink: the task is one position target for one site over a chain of
7 or 10 joints, which is ten lines of linear algebra on ``mujoco.mj_jacSite``; mink (a QP per step
with its solver dependencies) would add a dependency for constraints this controller meets by
clipping. Step (Wampler 1986; Buss 2004)::

    Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ e  +  (I − J⁺ J) k_rest (q_rest − q)

with ``e`` the position error [m], ``J`` (3, k) the site's translational Jacobian over the chain,
``λ`` the damping [m], and a null-space pull towards a rest posture (the redundant joints would
otherwise drift); angles are clipped to the joint limits after each step, and a joint at a limit
that the step would push further out is taken out of the chain for that step (so the others make
up for it instead of the solve stalling against the limit).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from services.limbs.kinematics import WRIST_SITE, RobotKinematics


@dataclass(frozen=True)
class IkResult:
    """Joint angles ``q_rad`` (k,), the remaining position error ``error_m`` [m] and the
    ``iterations`` spent."""

    q_rad: np.ndarray
    error_m: float
    iterations: int


def _solve3(a: np.ndarray, ridge: float, b: np.ndarray) -> np.ndarray:
    """``(a + ridge·I)⁻¹ b`` for a symmetric 3×3 ``a`` by Cramer's rule on Python floats: a tenth of
    ``np.linalg.solve``'s call overhead at this size, which dominated an IK iteration."""
    (a00, a01, a02), (_, a11, a12), (_, _, a22) = a.tolist()
    a00, a11, a22 = a00 + ridge, a11 + ridge, a22 + ridge
    b0, b1, b2 = b.tolist()
    c00, c01, c02 = a11 * a22 - a12 * a12, a02 * a12 - a01 * a22, a01 * a12 - a02 * a11
    c11, c12, c22 = a00 * a22 - a02 * a02, a01 * a02 - a00 * a12, a00 * a11 - a01 * a01
    det = a00 * c00 + a01 * c01 + a02 * c02
    return np.array(
        [
            (c00 * b0 + c01 * b1 + c02 * b2) / det,
            (c01 * b0 + c11 * b1 + c12 * b2) / det,
            (c02 * b0 + c12 * b1 + c22 * b2) / det,
        ]
    )


class WristIk:
    """DLS IK of ``site`` over ``joints`` on ``kinematics`` (the other joints stay as set there).

    Parameters: ``damping_m`` (λ), ``rest_gain`` (k_rest, per iteration), ``tolerance_m`` (stop below
    this error), ``max_iterations`` per solve, ``max_step_rad`` (the most a joint moves from one
    sample of a tracked path to the next: 0.02 rad per 5 ms is 4 rad/s; where the path leaves the
    reach the solution would otherwise jump between branches), and, in :meth:`track`,
    ``retry_iterations`` more iterations on a sample whose error is still above ``retry_above_m``
    after ``iterations_per_sample`` (near a joint limit three were not enough: give left's mapped
    path was followed to 1.06 mm, with the retry 0.78 mm; a retry from 0.2 mm on gave 0.39 mm but
    put so many samples at 15 iterations that the step's p99 went from 0.26 to 0.67 ms), except
    along a stretch where a retry did not help (out of reach: place left), see :meth:`sample_step`.
    """

    def __init__(
        self,
        kinematics: RobotKinematics,
        joints: Sequence[str],
        site: str = WRIST_SITE,
        damping_m: float = 0.01,
        rest_gain: float = 0.05,
        tolerance_m: float = 1e-5,
        max_iterations: int = 50,
        max_step_rad: float = 0.02,
        iterations_per_sample: int = 3,
        retry_above_m: float = 8e-4,
        retry_iterations: int = 12,
    ) -> None:
        if not joints:
            raise ValueError("the IK chain needs at least one joint")
        self.kinematics = kinematics
        self.joints = tuple(joints)
        self.site = site
        self.damping_m = damping_m
        self.rest_gain = rest_gain
        self.tolerance_m = tolerance_m
        self.max_iterations = max_iterations
        if iterations_per_sample < 1:
            raise ValueError(f"iterations_per_sample must be at least 1, got {iterations_per_sample}")
        self.iterations_per_sample = iterations_per_sample
        self.max_step_rad = max_step_rad
        self.retry_above_m = retry_above_m
        self.retry_iterations = retry_iterations
        self._qadr = kinematics.qpos_address(self.joints)
        self._dof = kinematics.dof_address(self.joints)
        self._lo, self._hi = kinematics.limits(self.joints)
        self._site_id = kinematics.model.site(site).id
        nv = kinematics.model.nv
        self._jac_p, self._jac_r = np.zeros((3, nv)), np.zeros((3, nv))

    def position(self, q_rad: np.ndarray) -> np.ndarray:
        """Site position (3,) [m] in the chest frame with the chain at ``q_rad`` (k,)."""
        d = self.kinematics.data
        d.qpos[self._qadr] = q_rad
        mujoco.mj_kinematics(self.kinematics.model, d)
        return self.kinematics.world_to_chest(d.site_xpos[self._site_id].copy())

    def jacobian(self, q_rad: np.ndarray) -> np.ndarray:
        """Translational Jacobian (3, k) [m/rad] of the site over the chain at ``q_rad`` (k,)."""
        m, d = self.kinematics.model, self.kinematics.data
        d.qpos[self._qadr] = q_rad
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_jacSite(m, d, self._jac_p, self._jac_r, self._site_id)
        return self._jac_p[:, self._dof].copy()

    def solve(
        self,
        target_chest_m: np.ndarray,
        q_init_rad: np.ndarray,
        q_rest_rad: np.ndarray | None = None,
        max_iterations: int | None = None,
    ) -> IkResult:
        """Angles (k,) [rad] putting the site at ``target_chest_m`` (3,) [m], from ``q_init_rad`` (k,),
        in at most ``max_iterations`` steps (default: the solver's)."""
        target = np.asarray(target_chest_m, float)
        if target.shape != (3,) or not np.all(np.isfinite(target)):
            raise ValueError(f"IK target must be a finite point (3,) [m] in the chest frame, got {target!r}")
        target_world = self.kinematics.chest_to_world(target)
        q = np.clip(np.asarray(q_init_rad, float).copy(), self._lo, self._hi)
        rest = q.copy() if q_rest_rad is None else np.asarray(q_rest_rad, float)
        budget = self.max_iterations if max_iterations is None else max_iterations
        m, d = self.kinematics.model, self.kinematics.data
        for iteration in range(budget + 1):
            d.qpos[self._qadr] = q
            mujoco.mj_kinematics(m, d)
            e = target_world - d.site_xpos[self._site_id]
            error = float(np.sqrt(e @ e))
            if error < self.tolerance_m or iteration == budget:
                return IkResult(q, error, iteration)
            mujoco.mj_comPos(m, d)
            mujoco.mj_jacSite(m, d, self._jac_p, None, self._site_id)
            jac = self._jac_p[:, self._dof]
            step = self._step(jac, e, rest - q)
            # joints at a limit that the step pushes further out leave the chain for this step
            blocked = ((q <= self._lo) & (step < 0)) | ((q >= self._hi) & (step > 0))
            if blocked.any():
                step = self._step(np.where(blocked[None, :], 0.0, jac), e, np.where(blocked, 0.0, rest - q))
            q = np.clip(q + step, self._lo, self._hi)
        raise AssertionError("unreachable: the loop returns at iteration == budget")

    def _step(self, jac: np.ndarray, error_m: np.ndarray, to_rest_rad: np.ndarray) -> np.ndarray:
        jjt = jac @ jac.T
        step = jac.T @ _solve3(jjt, self.damping_m**2, error_m)
        if self.rest_gain == 0.0:
            return step
        # (I − J⁺J) v = v − Jᵀ (JJᵀ)⁻¹ J v, with a tiny ridge where J loses rank
        pull = self.rest_gain * to_rest_rad
        return step + pull - jac.T @ _solve3(jjt, 1e-9, jac @ pull)

    def sample_step(
        self, point_chest_m: np.ndarray, q_rad: np.ndarray, q_rest_rad: np.ndarray, retry: bool
    ) -> tuple[IkResult, bool]:
        """One sample of a tracked path: ``iterations_per_sample`` iterations from the previous
        sample's ``q_rad``, and, if ``retry`` and the error is still above ``retry_above_m``,
        ``retry_iterations`` more. Returns the result and whether to retry on the next sample: not
        after a retry that did not get below ``retry_above_m`` (the path is out of reach there, and
        more iterations only cost time) until a sample gets below it again."""
        result = self.solve(point_chest_m, q_rad, q_rest_rad, self.iterations_per_sample)
        if result.error_m <= self.retry_above_m:
            return result, True
        if not retry:
            return result, False
        more = self.solve(point_chest_m, result.q_rad, q_rest_rad, self.retry_iterations)
        combined = IkResult(more.q_rad, more.error_m, result.iterations + more.iterations)
        return combined, more.error_m <= self.retry_above_m

    def track(
        self,
        path_chest_m: np.ndarray,
        q_init_rad: np.ndarray,
        other_joints: Sequence[str] = (),
        other_path_rad: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Angles (n, k) [rad] following ``path_chest_m`` (n, 3) [m], each solve warm-started from the
        previous one, limited to ``iterations_per_sample`` steps and pulled towards the first, and
        the position errors (n,) [m]. Joints outside
        the chain that move meanwhile (the torso under a human-like arm) are ``other_joints`` with
        their angles ``other_path_rad`` (n, m) [rad]."""
        path = np.asarray(path_chest_m, float)
        if path.ndim != 2 or path.shape[1] != 3:
            raise ValueError(f"path must have shape (n, 3) [m], got {path.shape}")
        other_adr = self.kinematics.qpos_address(other_joints) if other_joints else None
        if other_adr is not None and (
            other_path_rad is None or np.shape(other_path_rad) != (len(path), len(other_adr))
        ):
            raise ValueError(f"other_path_rad must have shape ({len(path)}, {len(other_joints)}) [rad]")
        if other_adr is not None and other_path_rad is not None:
            self.kinematics.data.qpos[other_adr] = other_path_rad[0]
        first = self.solve(path[0], q_init_rad)
        rest = first.q_rad
        out, errors = np.empty((len(path), len(self.joints))), np.empty(len(path))
        q = rest
        retry = True
        for i, point in enumerate(path):
            if other_adr is not None and other_path_rad is not None:
                self.kinematics.data.qpos[other_adr] = other_path_rad[i]
            if i == 0:
                result = self.solve(point, q, rest)
            else:
                result, retry = self.sample_step(point, q, rest, retry)
            if i > 0 and np.max(np.abs(result.q_rad - q)) > self.max_step_rad:
                bounded = q + np.clip(result.q_rad - q, -self.max_step_rad, self.max_step_rad)
                result = IkResult(bounded, float(np.linalg.norm(point - self.position(bounded))), result.iterations)
            q = result.q_rad
            out[i], errors[i] = q, result.error_m
        return out, errors
