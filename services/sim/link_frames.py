"""Every link of the robot as a frame, in its URDF parent link, so ``sim/tf`` is the URDF's tree.

The iCub is loaded from its URDF (:mod:`sim.icub`), so each link that moves is a MuJoCo body of
the same name (a MuJoCo body frame is the URDF link frame: the joint origin; the inertial frame
is separate). The scene compiles with ``fusestatic`` (:mod:`sim.scene`): the ~180 links fixed to
their parent (sensors, skin patches, DH frames) are merged into it, so their frames come from the
URDF's fixed-joint origins. Mapping MJCF bodies to URDF links is therefore by name, and a fused
link is placed from the body it was merged into plus the URDF's constant offset.

Two kinds of rows: *moving* (each URDF joint whose child is a body, and each body Surrogate adds,
the eyes of :func:`sim.robot.add_eyes`, in its parent body), computed from the current state;
*fixed* (fixed joints between links merged into the same body): constant. Positions in [m],
quaternions ``[x, y, z, w]`` (MuJoCo's ``[w, x, y, z]`` stays inside).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from sim.robot import ROOT_BODY


@dataclass(frozen=True)
class LinkPoses:
    """Poses of ``child[i]`` in ``parent[i]``: ``position`` (n, 3) [m], ``quaternion`` (n, 4) xyzw."""

    parent: list[str]
    child: list[str]
    position: np.ndarray
    quaternion: np.ndarray


@dataclass(frozen=True)
class UrdfJoint:
    parent: str
    child: str
    position: np.ndarray
    """Joint origin in the parent link (3,) [m]."""
    quaternion: np.ndarray
    """Joint origin rotation (4,) wxyz (URDF ``rpy``: fixed-axis roll, pitch, yaw)."""


def _rpy_quat(rpy: np.ndarray) -> np.ndarray:
    """wxyz of URDF ``rpy`` (R = Rz(yaw) · Ry(pitch) · Rx(roll))."""
    r, p, y = (float(v) / 2 for v in rpy)
    qx = np.array([np.cos(r), np.sin(r), 0.0, 0.0])
    qy = np.array([np.cos(p), 0.0, np.sin(p), 0.0])
    qz = np.array([np.cos(y), 0.0, 0.0, np.sin(y)])
    return _quat_mul(qz[None], _quat_mul(qy[None], qx[None]))[0]


def read_urdf_joints(path: Path) -> tuple[list[str], list[UrdfJoint]]:
    """The link names and joints of a URDF file, in file order."""
    root = ET.parse(path).getroot()
    links = [str(link.get("name")) for link in root.findall("link")]
    joints = []
    for joint in root.findall("joint"):
        origin = joint.find("origin")
        xyz = np.array([float(v) for v in (origin.get("xyz", "0 0 0") if origin is not None else "0 0 0").split()])
        rpy = np.array([float(v) for v in (origin.get("rpy", "0 0 0") if origin is not None else "0 0 0").split()])
        parent, child = joint.find("parent"), joint.find("child")
        if parent is None or child is None:
            raise ValueError(f"{path}: joint {joint.get('name')!r} lacks a parent or a child link")
        joints.append(UrdfJoint(str(parent.get("link")), str(child.get("link")), xyz, _rpy_quat(rpy)))
    return links, joints


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise Hamilton product of (n, 4) wxyz quaternions."""
    aw, ax, ay, az = a.T
    bw, bx, by, bz = b.T
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=1,
    )


def _conj(q: np.ndarray) -> np.ndarray:
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def _rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate (n, 3) vectors by (n, 4) wxyz quaternions."""
    qv = np.concatenate([np.zeros((len(v), 1)), v], axis=1)
    return _quat_mul(_quat_mul(q, qv), _conj(q))[:, 1:]


def _matrix(q_wxyz: np.ndarray) -> np.ndarray:
    """(3, 3) rotation of one wxyz quaternion."""
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.ascontiguousarray(q_wxyz, dtype=float))
    return mat.reshape(3, 3)


def _xyzw(q_wxyz: np.ndarray) -> np.ndarray:
    q = q_wxyz[:, [1, 2, 3, 0]]
    return q * np.where(q[:, 3:4] < 0, -1.0, 1.0)  # one hemisphere: w >= 0


class LinkTree:
    """Every URDF link (and every body Surrogate adds under ``root_link``) in its parent link."""

    def __init__(self, model: mujoco.MjModel, urdf: Path, root: str = ROOT_BODY) -> None:
        links, joints = read_urdf_joints(urdf)
        self.root = root
        self.links: list[str] = list(links)
        """Every URDF link name: the frames a URDF viewer needs in the tree."""
        body_of = {model.body(i).name: i for i in range(model.nbody)}
        if root not in body_of:
            raise ValueError(f"the model has no body {root!r} (the URDF's root link)")
        # each link's anchor: the body it is (or was merged into) and its constant pose there
        anchor: dict[str, tuple[int, np.ndarray, np.ndarray]] = {root: (body_of[root], np.zeros(3), np.eye(4)[0])}
        pending = list(joints)
        moving: list[tuple[str, str, int, np.ndarray, np.ndarray, int]] = []
        fixed: list[tuple[str, str, np.ndarray, np.ndarray]] = []
        while pending:
            progressed = [j for j in pending if j.parent in anchor]
            if not progressed:
                raise ValueError(f"{urdf}: links not connected to {root!r}: {sorted({j.child for j in pending})[:5]}")
            for j in progressed:
                body, p_off, q_off = anchor[j.parent]
                if j.child in body_of:
                    anchor[j.child] = (body_of[j.child], np.zeros(3), np.eye(4)[0])
                    moving.append((j.parent, j.child, body, p_off, q_off, body_of[j.child]))
                else:
                    p = p_off + _rotate(q_off[None], j.position[None])[0]
                    anchor[j.child] = (body, p, _quat_mul(q_off[None], j.quaternion[None])[0])
                    fixed.append((j.parent, j.child, j.position, j.quaternion))
            pending = [j for j in pending if j.parent not in anchor or j.child not in anchor]
        named = {name for _, name, *_ in moving} | {root}
        for body in range(model.nbody):  # bodies Surrogate adds below a link (the eyes)
            name, parent = model.body(body).name, int(model.body_parentid[body])
            if name not in named and name not in anchor and model.body(parent).name in named:
                moving.append((model.body(parent).name, name, parent, np.zeros(3), np.eye(4)[0], body))
                named.add(name)
        self.extra_bodies = sorted(named - set(links))
        self._moving_names = [(m[0], m[1]) for m in moving]
        self._anchor_body = np.array([m[2] for m in moving], dtype=int)
        self._offset_p = np.array([m[3] for m in moving]).reshape(-1, 3)
        self._offset_q = np.array([m[4] for m in moving]).reshape(-1, 4)
        self._child_body = np.array([m[5] for m in moving], dtype=int)
        self._offset_rot = np.array([_matrix(q) for q in self._offset_q]).reshape(-1, 3, 3)
        self._moving_parents = [p for p, _ in self._moving_names]
        self._moving_children = [c for _, c in self._moving_names]
        self._fixed = LinkPoses(
            [f[0] for f in fixed],
            [f[1] for f in fixed],
            np.array([f[2] for f in fixed]).reshape(-1, 3),
            _xyzw(np.array([f[3] for f in fixed]).reshape(-1, 4)),
        )

    @property
    def moving_count(self) -> int:
        return len(self._moving_names)

    @property
    def fixed_count(self) -> int:
        return len(self._fixed.child)

    def fixed_poses(self) -> LinkPoses:
        """The links fixed to their parent (constant URDF joint origins)."""
        return self._fixed

    def moving_poses(self, data: mujoco.MjData) -> LinkPoses:
        """Each moving link in its parent link, from the current body poses."""
        rot_anchor = data.xmat[self._anchor_body].reshape(-1, 3, 3)
        offset = data.xpos[self._child_body] - data.xpos[self._anchor_body]
        in_anchor = np.einsum("nji,nj->ni", rot_anchor, offset) - self._offset_p  # R_aᵀ (p_c − p_a) − p_off
        position = np.einsum("nji,nj->ni", self._offset_rot, in_anchor)  # R_offᵀ (...)
        q_parent = _quat_mul(data.xquat[self._anchor_body], self._offset_q)
        quaternion = _quat_mul(_conj(q_parent), data.xquat[self._child_body])
        return LinkPoses(self._moving_parents, self._moving_children, position, _xyzw(quaternion))
