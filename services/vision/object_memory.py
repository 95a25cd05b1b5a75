"""The objects and body parts vision has localised, kept in the map frame after they leave the view.

Each entry is a pose in ``map`` with a covariance (6, 6) of ``[x, y, z, rx, ry, rz]`` (position
[m²], then a small rotation vector applied on the left [rad²], both in ``map``), the stamp it was
last seen and how often. A new sighting of the same ``object_id``:

- is first compared with the memory: if its position is farther than the χ² gate (3 dof,
  99.9 %) from the remembered one, the object has moved (someone took the can, the user
  shifted in the chair) and the sighting replaces the entry;
- otherwise the two are fused as two Gaussian estimates (a Kalman update with ``H = I``):
  position and rotation vector, each in the map frame.

While unseen, an entry's covariance grows with time (``drift`` per √s, a random walk: people
move, objects get nudged), so an old memory counts for less against a fresh sighting; its pose
does not change.

A detection arrives in the camera frame; :func:`to_map` carries it and its covariance into the
map with the camera's SLAM pose and that pose's covariance (first order).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from services.vision.slam import se3

CHI2_3DOF_999 = 16.27
"""99.9 % quantile of χ² with 3 degrees of freedom (the gate on a position)."""


@dataclass(frozen=True)
class MapObject:
    """One memorised object: ``map_from_object`` (4, 4), ``covariance`` (6, 6) in ``map``."""

    object_id: str
    kind: str
    map_from_object: np.ndarray
    covariance: np.ndarray
    last_seen_ns: int
    sightings: int


def to_map(
    map_from_camera: np.ndarray,
    camera_covariance: np.ndarray,
    camera_from_object: np.ndarray,
    object_covariance: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The object's pose in ``map`` (4, 4) and its covariance (6, 6), from the camera's pose in
    ``map`` (4, 4; covariance (6, 6) of a left twist ``[rho, phi]`` in ``map``, as
    :class:`~services.vision.slam.tracker.SlamEstimate` gives it) and the object's pose in the
    camera optical frame (4, 4; covariance (6, 6) of ``[position, left rotation]`` there).

    First order: the object's own uncertainty is rotated into ``map``; the camera's moves the
    object's position ``p`` by ``ρ + φ × p`` and turns it by ``φ``."""
    pose = map_from_camera @ camera_from_object
    rotate = np.zeros((6, 6))
    rotate[:3, :3] = map_from_camera[:3, :3]
    rotate[3:, 3:] = map_from_camera[:3, :3]
    lever = np.eye(6)
    lever[:3, 3:] = -se3.skew(pose[:3, 3])
    covariance = rotate @ object_covariance @ rotate.T + lever @ camera_covariance @ lever.T
    return pose, 0.5 * (covariance + covariance.T)


class ObjectMemory:
    """Memorised objects by id; see the module docstring."""

    def __init__(self, drift_m_per_sqrt_s: float = 0.002, drift_rad_per_sqrt_s: float = 0.005) -> None:
        if drift_m_per_sqrt_s < 0 or drift_rad_per_sqrt_s < 0:
            raise ValueError(f"drift must be >= 0, got {drift_m_per_sqrt_s} m/√s and {drift_rad_per_sqrt_s} rad/√s")
        self.drift_m_per_sqrt_s = drift_m_per_sqrt_s
        self.drift_rad_per_sqrt_s = drift_rad_per_sqrt_s
        self._objects: dict[str, MapObject] = {}
        self.replaced = 0

    def observe(
        self, object_id: str, kind: str, map_from_object: np.ndarray, covariance: np.ndarray, stamp_ns: int
    ) -> MapObject:
        """Fuse a sighting (pose (4, 4) and covariance (6, 6) in ``map``) at ``stamp_ns``."""
        if np.shape(map_from_object) != (4, 4) or np.shape(covariance) != (6, 6):
            raise ValueError(
                f"{object_id}: pose must be (4, 4) and covariance (6, 6), got {np.shape(map_from_object)} and {np.shape(covariance)}"
            )
        if not np.all(np.isfinite(map_from_object)) or not np.all(np.isfinite(covariance)):
            raise ValueError(f"{object_id}: pose and covariance must be finite")
        old = self._objects.get(object_id)
        if old is not None and stamp_ns < old.last_seen_ns:
            raise ValueError(
                f"{object_id}: sighting at {stamp_ns} ns is older than the last one at {old.last_seen_ns} ns"
            )
        if old is None or old.kind != kind:
            entry = MapObject(
                object_id, kind, np.array(map_from_object, float), np.array(covariance, float), stamp_ns, 1
            )
        else:
            prior = self._aged(old, stamp_ns)
            offset = map_from_object[:3, 3] - prior.map_from_object[:3, 3]
            spread = prior.covariance[:3, :3] + covariance[:3, :3]
            if float(offset @ np.linalg.solve(spread, offset)) > CHI2_3DOF_999:
                self.replaced += 1
                entry = MapObject(
                    object_id,
                    kind,
                    np.array(map_from_object, float),
                    np.array(covariance, float),
                    stamp_ns,
                    old.sightings + 1,
                )
            else:
                entry = _fuse(prior, map_from_object, covariance, stamp_ns)
        self._objects[object_id] = entry
        return entry

    def objects(self, stamp_ns: int | None = None) -> list[MapObject]:
        """Every entry, sorted by id; with ``stamp_ns``, covariances aged to that time."""
        entries = [self._objects[k] for k in sorted(self._objects)]
        return entries if stamp_ns is None else [self._aged(e, stamp_ns) for e in entries]

    def get(self, object_id: str) -> MapObject | None:
        return self._objects.get(object_id)

    def _aged(self, entry: MapObject, stamp_ns: int) -> MapObject:
        elapsed_s = max(stamp_ns - entry.last_seen_ns, 0) * 1e-9
        growth = np.diag([self.drift_m_per_sqrt_s**2 * elapsed_s] * 3 + [self.drift_rad_per_sqrt_s**2 * elapsed_s] * 3)
        return replace(entry, covariance=entry.covariance + growth)


def _fuse(prior: MapObject, map_from_object: np.ndarray, covariance: np.ndarray, stamp_ns: int) -> MapObject:
    """Two Gaussian estimates of one pose combined: ``x = x0 + K (x1 − x0)``, ``K = P0 (P0 + P1)⁻¹``."""
    difference = np.concatenate(
        [
            map_from_object[:3, 3] - prior.map_from_object[:3, 3],
            se3.log(
                se3.from_rotation_translation(map_from_object[:3, :3] @ prior.map_from_object[:3, :3].T, np.zeros(3))
            )[3:],
        ]
    )
    gain = prior.covariance @ np.linalg.inv(prior.covariance + covariance)
    step = gain @ difference
    rotation = se3.exp(np.concatenate([np.zeros(3), step[3:]]))[:3, :3] @ prior.map_from_object[:3, :3]
    pose = se3.from_rotation_translation(rotation, prior.map_from_object[:3, 3] + step[:3])
    fused = (np.eye(6) - gain) @ prior.covariance
    return MapObject(prior.object_id, prior.kind, pose, 0.5 * (fused + fused.T), stamp_ns, prior.sightings + 1)
