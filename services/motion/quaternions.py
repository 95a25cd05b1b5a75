"""Unit quaternions in the wire's order ``[x, y, z, w]`` (scalar last), vectorised over rows.

Orientation ``q`` of a frame B in a frame A maps B's coordinates to A's. Euler angles are
``(yaw, pitch, roll)`` [rad] of the intrinsic z-y'-x'' sequence, ``R = Rz(yaw) Ry(pitch) Rx(roll)``
(yaw about the parent's up axis, positive to the left; pitch about the turned y (left) axis,
positive looks down; roll about the final x (forward) axis): used for figures and the jerk
measure only, never for regression.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


class QuaternionError(ValueError):
    """An array that is not a set of quaternions ``(..., 4)`` with non-zero, finite norm."""


def as_quaternions(q: np.ndarray, name: str = "quaternions") -> np.ndarray:
    """Check ``q`` (n, 4) or (4,) ``[x, y, z, w]`` and return it normalised, as float (n, 4)."""
    arr = np.asarray(q, dtype=float)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 4:
        raise QuaternionError(f"{name} must have shape (n, 4) in [x, y, z, w] order, got {np.shape(q)}")
    if not np.all(np.isfinite(arr)):
        raise QuaternionError(f"{name} hold NaN or infinite values")
    norms = np.linalg.norm(arr, axis=1)
    if np.any(norms < 1e-9):
        raise QuaternionError(f"{name} hold a zero quaternion (row {int(np.argmin(norms))}); expected unit norm")
    return arr / norms[:, None]


def multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a ⊗ b`` of (n, 4) or (4,) quaternions (broadcast over rows)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )


def conjugate(q: np.ndarray) -> np.ndarray:
    """The inverse of unit quaternions ``q`` (..., 4)."""
    out = np.array(q, dtype=float, copy=True)
    out[..., :3] *= -1.0
    return out


def align_hemisphere(q: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """``q`` (n, 4) with each row's sign flipped where needed so that ``q · reference ≥ 0`` (``q`` and
    ``−q`` are the same rotation)."""
    q = np.asarray(q, float)
    signs = np.where(q @ np.asarray(reference, float) < 0.0, -1.0, 1.0)
    return q * signs[:, None]


def mean(q: np.ndarray) -> np.ndarray:
    """Markley's average rotation (4,) of quaternions (n, 4): the principal eigenvector of ``Σ q qᵀ``,
    which no sign flip of any row changes; returned with ``w ≥ 0``."""
    q = as_quaternions(q)
    _, vectors = np.linalg.eigh(q.T @ q)
    out = vectors[:, -1]
    return out if out[3] >= 0 else -out


def log_map(q: np.ndarray) -> np.ndarray:
    """Rotation vectors (n, 3) [rad] (axis × angle, angle in [0, π]) of unit quaternions (n, 4)."""
    return np.asarray(Rotation.from_quat(as_quaternions(q)).as_rotvec(), dtype=float)


def exp_map(v: np.ndarray) -> np.ndarray:
    """Unit quaternions (n, 4), ``w ≥ 0``, of rotation vectors (n, 3) [rad]."""
    q = np.asarray(Rotation.from_rotvec(np.atleast_2d(np.asarray(v, float))).as_quat(), dtype=float)
    return np.where(q[:, 3:4] < 0, -q, q)


def to_euler_ypr(q: np.ndarray) -> np.ndarray:
    """(n, 3) ``(yaw, pitch, roll)`` [rad] of the z-y'-x'' sequence (see the module docstring)."""
    return np.asarray(Rotation.from_quat(as_quaternions(q)).as_euler("ZYX"), dtype=float)


def from_euler_ypr(ypr: np.ndarray) -> np.ndarray:
    """Unit quaternions (n, 4), ``w ≥ 0``, from (n, 3) ``(yaw, pitch, roll)`` [rad] (z-y'-x'')."""
    q = np.asarray(Rotation.from_euler("ZYX", np.atleast_2d(np.asarray(ypr, float))).as_quat(), dtype=float)
    return np.where(q[:, 3:4] < 0, -q, q)


def make_continuous(q: np.ndarray) -> np.ndarray:
    """A copy of the time series ``q`` (n, 4) whose consecutive rows lie in the same hemisphere."""
    out = as_quaternions(q).copy()
    for i in range(1, len(out)):
        if out[i] @ out[i - 1] < 0:
            out[i] *= -1.0
    return out


def from_rotation_matrix(matrix: np.ndarray) -> np.ndarray:
    """Unit quaternion (4,) ``[x, y, z, w]``, ``w ≥ 0``, of a rotation matrix (3, 3)."""
    q = np.asarray(Rotation.from_matrix(np.asarray(matrix, float)).as_quat(), dtype=float)
    return q if q[3] >= 0 else -q
