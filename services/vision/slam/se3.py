"""Rigid transforms as 4x4 matrices and their tangent space, for the pose filter.

A twist ``xi`` (6,) is ``[rho (3) [m], phi (3) [rad]]``; ``exp(xi)`` is the SE(3) exponential.
A pose ``T_a_b`` (4, 4) maps points of frame ``b`` into frame ``a``. A *right* perturbation
``T · exp(xi)`` is expressed in the child frame ``b``, a *left* one ``exp(xi) · T`` in ``a``.
"""

from __future__ import annotations

import mujoco
import numpy as np


def skew(v: np.ndarray) -> np.ndarray:
    """The cross-product matrix (3, 3) of ``v`` (3,)."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _so3_exp(phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation (3, 3) and the left Jacobian ``V`` (3, 3) of the rotation vector ``phi`` [rad]."""
    angle = float(np.linalg.norm(phi))
    k = skew(phi)
    if angle < 1e-8:
        return np.eye(3) + k, np.eye(3) + 0.5 * k
    a = np.sin(angle) / angle
    b = (1 - np.cos(angle)) / angle**2
    c = (angle - np.sin(angle)) / angle**3
    return np.eye(3) + a * k + b * k @ k, np.eye(3) + b * k + c * k @ k


def exp(xi: np.ndarray) -> np.ndarray:
    """The pose (4, 4) of the twist ``xi`` (6,) ``[rho [m], phi [rad]]``."""
    rotation, v = _so3_exp(np.asarray(xi[3:], float))
    out = np.eye(4)
    out[:3, :3] = rotation
    out[:3, 3] = v @ np.asarray(xi[:3], float)
    return out


def log(pose: np.ndarray) -> np.ndarray:
    """The twist (6,) of ``pose`` (4, 4), inverse of :func:`exp` for rotations below π."""
    rotation = pose[:3, :3]
    cos_angle = np.clip((np.trace(rotation) - 1) / 2, -1.0, 1.0)
    angle = float(np.arccos(cos_angle))
    if angle < 1e-8:
        phi = 0.5 * np.array(
            [rotation[2, 1] - rotation[1, 2], rotation[0, 2] - rotation[2, 0], rotation[1, 0] - rotation[0, 1]]
        )
    else:
        axis = np.array(
            [rotation[2, 1] - rotation[1, 2], rotation[0, 2] - rotation[2, 0], rotation[1, 0] - rotation[0, 1]]
        )
        phi = angle / (2 * np.sin(angle)) * axis
    _, v = _so3_exp(phi)
    return np.concatenate([np.linalg.solve(v, pose[:3, 3]), phi])


def inverse(pose: np.ndarray) -> np.ndarray:
    """``pose⁻¹`` (4, 4) of a rigid ``pose`` (4, 4)."""
    out = np.eye(4)
    out[:3, :3] = pose[:3, :3].T
    out[:3, 3] = -pose[:3, :3].T @ pose[:3, 3]
    return out


def adjoint(pose: np.ndarray) -> np.ndarray:
    """``Ad(T)`` (6, 6) for twists ``[rho, phi]``: ``T · exp(xi) = exp(Ad(T) xi) · T``."""
    rotation, translation = pose[:3, :3], pose[:3, 3]
    out = np.zeros((6, 6))
    out[:3, :3] = rotation
    out[3:, 3:] = rotation
    out[:3, 3:] = skew(translation) @ rotation
    return out


def from_rotation_translation(rotation: np.ndarray, translation_m: np.ndarray) -> np.ndarray:
    """The pose (4, 4) of a rotation (3, 3) and a translation (3,) [m]."""
    out = np.eye(4)
    out[:3, :3] = rotation
    out[:3, 3] = translation_m
    return out


def quaternion_xyzw_to_rotation(q: np.ndarray) -> np.ndarray:
    """Rotation (3, 3) of a unit quaternion ``[x, y, z, w]`` (normalised first)."""
    x, y, z, w = np.asarray(q, float) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def rotation_to_quaternion_xyzw(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternion ``[x, y, z, w]`` (w ≥ 0) of a rotation (3, 3), by MuJoCo's ``mju_mat2Quat``
    (already a dependency; ~20× faster than SciPy's ``from_matrix`` on one matrix, which the
    service calls for every pose it publishes). MuJoCo's ``[w, x, y, z]`` is reordered here."""
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(rotation, dtype=float)[:3, :3].reshape(-1))
    xyzw = np.array([q[1], q[2], q[3], q[0]])
    return -xyzw if xyzw[3] < 0 else xyzw


def translation_error_m(estimate: np.ndarray, truth: np.ndarray) -> float:
    """Distance [m] between the origins of two poses (4, 4)."""
    return float(np.linalg.norm(estimate[:3, 3] - truth[:3, 3]))


def rotation_error_rad(estimate: np.ndarray, truth: np.ndarray) -> float:
    """Angle [rad] of ``estimate⁻¹ · truth``'s rotation."""
    relative = estimate[:3, :3].T @ truth[:3, :3]
    return float(np.arccos(np.clip((np.trace(relative) - 1) / 2, -1.0, 1.0)))
