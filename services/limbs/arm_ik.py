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


class WristIk:
    """DLS IK of ``site`` over ``joints`` on ``kinematics`` (the other joints stay as set there).

    Parameters: ``damping_m`` (λ), ``rest_gain`` (k_rest, per iteration), ``tolerance_m`` (stop below
    this error), ``max_iterations`` per solve, ``max_step_rad`` (the most a joint moves from one
    sample of a tracked path to the next: 0.02 rad per 5 ms is 4 rad/s; where the path leaves the
    reach the solution would otherwise jump between branches).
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
        self.max_step_rad = max_step_rad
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
        self, target_chest_m: np.ndarray, q_init_rad: np.ndarray, q_rest_rad: np.ndarray | None = None
    ) -> IkResult:
        """Angles (k,) [rad] putting the site at ``target_chest_m`` (3,) [m], from ``q_init_rad`` (k,)."""
        target = np.asarray(target_chest_m, float)
        if target.shape != (3,) or not np.all(np.isfinite(target)):
            raise ValueError(f"IK target must be a finite point (3,) [m] in the chest frame, got {target!r}")
        q = np.clip(np.asarray(q_init_rad, float).copy(), self._lo, self._hi)
        rest = q.copy() if q_rest_rad is None else np.asarray(q_rest_rad, float)
        error = np.inf
        for iteration in range(1, self.max_iterations + 1):
            jac = self.jacobian(q)
            e = target - self.kinematics.world_to_chest(self.kinematics.data.site_xpos[self._site_id].copy())
            error = float(np.linalg.norm(e))
            if error < self.tolerance_m:
                return IkResult(q, error, iteration - 1)
            step = self._step(jac, e, rest - q)
            # joints at a limit that the step pushes further out leave the chain for this step
            blocked = ((q <= self._lo) & (step < 0)) | ((q >= self._hi) & (step > 0))
            if np.any(blocked):
                step = self._step(np.where(blocked[None, :], 0.0, jac), e, np.where(blocked, 0.0, rest - q))
            q = np.clip(q + step, self._lo, self._hi)
        error = float(np.linalg.norm(target - self.position(q)))
        return IkResult(q, error, self.max_iterations)

    def _step(self, jac: np.ndarray, error_m: np.ndarray, to_rest_rad: np.ndarray) -> np.ndarray:
        jjt = jac @ jac.T
        step = jac.T @ np.linalg.solve(jjt + self.damping_m**2 * np.eye(3), error_m)
        pinv = jac.T @ np.linalg.solve(jjt + 1e-9 * np.eye(3), np.eye(3))
        return step + (np.eye(len(step)) - pinv @ jac) @ (self.rest_gain * to_rest_rad)

    def track(
        self,
        path_chest_m: np.ndarray,
        q_init_rad: np.ndarray,
        other_joints: Sequence[str] = (),
        other_path_rad: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Angles (n, k) [rad] following ``path_chest_m`` (n, 3) [m], each solve warm-started from the
        previous one and pulled towards the first, and the position errors (n,) [m]. Joints outside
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
        for i, point in enumerate(path):
            if other_adr is not None and other_path_rad is not None:
                self.kinematics.data.qpos[other_adr] = other_path_rad[i]
            result = self.solve(point, q, rest)
            if i > 0 and np.max(np.abs(result.q_rad - q)) > self.max_step_rad:
                bounded = q + np.clip(result.q_rad - q, -self.max_step_rad, self.max_step_rad)
                result = IkResult(bounded, float(np.linalg.norm(point - self.position(bounded))), result.iterations)
            q = result.q_rad
            out[i], errors[i] = q, result.error_m
        return out, errors
