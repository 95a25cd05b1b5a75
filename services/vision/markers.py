"""ArUco markers: detection, pose, the two-solution ambiguity, and depth fusion (seed 001, III-B.1).

Per frame (RGB uint8 (H, W, 3), depth float32 (H, W) [m], intrinsics):

1. ``cv2.aruco.ArucoDetector`` (``DICT_4X4_50``) finds the markers; corners are refined to
   sub-pixel precision (``CORNER_REFINE_SUBPIX``, window 3 px: a 5 px window snaps to the inner
   bit corners at these sizes, see FACTS.md);
2. ``cv2.solvePnPGeneric`` with ``SOLVEPNP_IPPE_SQUARE`` gives both IPPE poses;
3. a plane is fitted to the depth pixels inside the marker quad (:mod:`.depth_refine`); its
   normal resolves the ambiguity (:mod:`.pose_ambiguity`);
4. the position becomes the intersection of the marker centre's viewing ray with that plane,
   the rotation's z axis the plane normal (x from the PnP solution, made orthogonal); if the
   depth is missing or disagrees with the PnP pose the PnP pose is kept, with a larger
   covariance and a lower confidence.

Markers of unknown id (no side length configured) are ignored.
"""

from __future__ import annotations

import logging

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from services.sim.camera import Intrinsics
from services.vision.depth_refine import PlaneFit, intersect_ray, marker_plane, quad_centre
from services.vision.frame_check import calibration_problem, depth_problem, rgb_problem
from services.vision.marker_pose import MarkerPose
from services.vision.pose_ambiguity import AmbiguityResolution, PoseCandidate, resolve_ambiguity
from sim.people import MARKER_SIDE_M
from sim.textures import ARUCO_DICTIONARY, HMD_MARKER_ID

log = logging.getLogger(__name__)

XTION_DISPARITY_PER_INVERSE_M = 2.85e-3
"""k = m/f of a PrimeSense structured-light sensor (Asus Xtion, Kinect v1): one disparity unit is
this change of 1/Z [1/m] (Khoshelham & Elberink 2012; the camera noise model's default)."""


class MarkerConfig(BaseModel):
    """Parameters of the marker pipeline."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    dictionary: str = Field(default=ARUCO_DICTIONARY, description="cv2.aruco predefined dictionary")
    marker_sides_m: dict[int, float] = Field(
        default={HMD_MARKER_ID: MARKER_SIDE_M}, description="known marker ids → side, black border included [m]"
    )
    corner_window_px: int = Field(default=3, ge=1, le=10, description="cornerSubPix half window [px]")
    depth_shrink: float = Field(default=0.8, gt=0, le=1, description="fit the plane inside the quad shrunk by this")
    min_depth_points: int = Field(default=40, ge=3, description="fewer valid depth pixels: no depth fusion")
    max_depth_disagreement: float = Field(
        default=0.08, gt=0, description="depth and PnP ranges differing by more than this fraction: keep PnP"
    )
    min_error_ratio: float = Field(default=2.0, gt=1, description="IPPE error ratio that decides without depth")
    corner_noise_px: float = Field(default=0.25, gt=0, description="assumed σ of a refined corner [px] (covariance)")
    registration_error_px: float = Field(
        default=0.8, ge=0, description="assumed σ of the colour-depth misregistration [px] (covariance)"
    )
    depth_lattice_per_inverse_m: float | None = Field(
        default=XTION_DISPARITY_PER_INVERSE_M,
        gt=0,
        description="the depth sensor's k (Z = 1/(k·d), integer d): depths snapped back onto that lattice "
        "before the plane fit (undoes the wire's millimetre rounding); None: a sensor without such a lattice",
    )
    search_margin: float = Field(
        default=1.0, ge=0, description="search window round the last markers: their box plus this many sides each way"
    )
    full_search_every: int = Field(
        default=15, ge=0, description="frames between whole-image searches while markers are tracked (0: always)"
    )


def _candidates(corners: np.ndarray, side_m: float, camera_matrix: np.ndarray) -> list[PoseCandidate]:
    half = side_m / 2.0
    object_points = np.array([[-half, half, 0], [half, half, 0], [half, -half, 0], [-half, -half, 0]], np.float64)
    ok, rvecs, tvecs, errors = cv2.solvePnPGeneric(
        object_points, corners.astype(np.float64), camera_matrix, None, flags=cv2.SOLVEPNP_IPPE_SQUARE
    )
    if not ok:
        return []
    return [
        PoseCandidate(cv2.Rodrigues(r)[0], t.reshape(3), float(np.asarray(e).reshape(-1)[0]))
        for r, t, e in zip(rvecs, tvecs, errors, strict=True)
    ]


def _rotation_with_normal(rotation: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """``rotation`` (3, 3) turned so its z axis is ``normal`` (3,), keeping its x in the plane."""
    z = normal / np.linalg.norm(normal)
    x = rotation[:, 0] - (rotation[:, 0] @ z) * z
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def _covariance(
    position: np.ndarray,
    rotation: np.ndarray,
    side_px: float,
    focal_px: float,
    plane: PlaneFit | None,
    corner_px: float,
    registration_px: float,
) -> np.ndarray:
    """6x6 covariance (see :class:`MarkerPose`) from first-order error propagation."""
    distance = float(np.linalg.norm(position))
    ray = position / distance
    centre_px = corner_px / np.sqrt(2.0)  # the centre is a mean of four corners (diagonals)
    lateral = (centre_px * distance / focal_px) ** 2
    if plane is not None:
        cosine = max(abs(float(plane.normal @ ray)), 0.1)
        # the plane's own fit, and the depth image sampled beside the colour pixel on a tilted plane
        slope = np.sqrt(1.0 - cosine**2) / cosine
        along = (plane.offset_std_m() / cosine) ** 2 + (registration_px * distance / focal_px * slope) ** 2
        # variances about the point spread's principal axes, taken as the marker's x and y (a square)
        tilt = plane.tilt_std_rad() ** 2
    else:
        along = (distance * 2.0 * corner_px / max(side_px, 1.0)) ** 2  # range from apparent size
        # a tilt θ changes the foreshortening by only 1 − cos θ ≈ θ²/2 of the side, so a side
        # error δ = 2σ leaves θ² ≈ 2δ/side undetermined: that is the variance
        tilt = np.full(2, 2.0 * 2.0 * corner_px / max(side_px, 1.0))
    spin = (2.0 * corner_px / max(side_px, 1.0)) ** 2
    position_cov = along * np.outer(ray, ray) + lateral * (np.eye(3) - np.outer(ray, ray))
    rotation_cov = rotation @ np.diag([tilt[0], tilt[1], spin]) @ rotation.T
    out = np.zeros((6, 6))
    out[:3, :3], out[3:, 3:] = position_cov, rotation_cov
    return out


def _confidence(reprojection_px: float, depth_refined: bool, ambiguous: bool) -> float:
    score = float(np.exp(-0.5 * (reprojection_px / 1.0) ** 2))
    if not depth_refined:
        score *= 0.6
    if ambiguous:
        score *= 0.5
    return score


class MarkerDetector:
    """Detects the configured ArUco markers and estimates their poses (see the module doc)."""

    def __init__(self, config: MarkerConfig | None = None) -> None:
        self.config = config or MarkerConfig()
        if not hasattr(cv2.aruco, self.config.dictionary):
            raise ValueError(f"unknown ArUco dictionary {self.config.dictionary!r} (e.g. 'DICT_4X4_50')")
        dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.config.dictionary))
        parameters = cv2.aruco.DetectorParameters()
        parameters.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        parameters.cornerRefinementWinSize = self.config.corner_window_px
        self._detector = cv2.aruco.ArucoDetector(dictionary, parameters)
        self._last_box: tuple[int, int, int, int] | None = None
        """Image box (x0, y0, x1, y1) [px] round the configured markers of the last frame."""
        self._frames_since_full = 0

    def detect(self, rgb: np.ndarray, depth: np.ndarray | None, intrinsics: Intrinsics | None) -> list[MarkerPose]:
        """The known markers seen in ``rgb`` (H, W, 3) uint8, refined with ``depth`` (H, W) [m]
        (``None``: colour only). A frame that cannot be used gives ``[]`` and a logged reason."""
        problem = calibration_problem(intrinsics)
        if problem is None and intrinsics is not None:
            problem = rgb_problem(rgb, intrinsics) or depth_problem(depth, intrinsics)
        if problem is not None or intrinsics is None:
            log.warning("marker frame skipped: %s", problem)
            return []
        found = self._find(rgb)
        if not found:
            return []
        camera_matrix = intrinsics.matrix()
        out = []
        for marker_id, corners in found:
            pose = self._pose(marker_id, corners, self.config.marker_sides_m[marker_id], depth, camera_matrix)
            if pose is not None:
                out.append(pose)
        return out

    def _find(self, rgb: np.ndarray) -> list[tuple[int, np.ndarray]]:
        """The configured markers' ids and corners (4, 2) [px]. While markers are tracked, only a
        window round their last box is searched (ArUco's cost grows with the image area: ~5 ms
        for 640x480 on one core), except every ``full_search_every`` frames; if the window holds
        none, the whole image is searched in the same frame, so a marker is never lost to it."""
        window = self._last_box if self._frames_since_full < self.config.full_search_every else None
        found = self._search(rgb, window) if window is not None else []
        if found:
            self._frames_since_full += 1
        else:
            found = self._search(rgb, None)
            self._frames_since_full = 0
        self._last_box = self._window_round(found, rgb.shape) if found else None
        return found

    def _search(self, rgb: np.ndarray, window: tuple[int, int, int, int] | None) -> list[tuple[int, np.ndarray]]:
        x0, y0, x1, y1 = window if window is not None else (0, 0, rgb.shape[1], rgb.shape[0])
        grey = cv2.cvtColor(np.ascontiguousarray(rgb[y0:y1, x0:x1]), cv2.COLOR_RGB2GRAY)
        corners_list, ids, _ = self._detector.detectMarkers(grey)
        if ids is None:
            return []
        found = []
        border = 2.0 * self.config.corner_window_px + 2.0  # a marker at the window's edge: search everything
        for corners, marker_id in zip(corners_list, ids.reshape(-1), strict=True):
            if int(marker_id) not in self.config.marker_sides_m:
                continue
            quad = corners.reshape(4, 2).astype(np.float64)
            if window is not None and (
                quad.min() < border or (quad[:, 0] > x1 - x0 - border).any() or (quad[:, 1] > y1 - y0 - border).any()
            ):
                return []
            found.append((int(marker_id), quad + np.array([x0, y0], np.float64)))
        return found

    def _window_round(self, found: list[tuple[int, np.ndarray]], shape: tuple[int, ...]) -> tuple[int, int, int, int]:
        corners = np.concatenate([quad for _, quad in found])
        low, high = corners.min(axis=0), corners.max(axis=0)
        pad = self.config.search_margin * float((high - low).max()) + 8.0
        x0, y0 = np.maximum(np.floor(low - pad), 0).astype(int)
        x1, y1 = np.ceil(high + pad).astype(int)
        return int(x0), int(y0), int(min(x1, shape[1])), int(min(y1, shape[0]))

    def _pose(
        self, marker_id: int, corners: np.ndarray, side_m: float, depth: np.ndarray | None, camera_matrix: np.ndarray
    ) -> MarkerPose | None:
        cfg = self.config
        candidates = _candidates(corners, side_m, camera_matrix)
        if not candidates:
            log.info("marker %d: solvePnP found no pose", marker_id)
            return None
        plane = None
        if depth is not None:
            plane = marker_plane(
                depth, camera_matrix, corners, cfg.depth_shrink, cfg.min_depth_points, cfg.depth_lattice_per_inverse_m
            )
        resolution: AmbiguityResolution = resolve_ambiguity(
            candidates, plane.normal if plane is not None else None, cfg.min_error_ratio
        )
        rotation, position = resolution.chosen.rotation, resolution.chosen.translation_m
        refined = False
        if plane is not None:
            hit = intersect_ray(plane, quad_centre(corners), camera_matrix)
            pnp_range = float(np.linalg.norm(position))
            if hit is not None and abs(np.linalg.norm(hit) - pnp_range) <= cfg.max_depth_disagreement * pnp_range:
                rotation, position, refined = _rotation_with_normal(rotation, plane.normal), hit, True
            else:
                log.info("marker %d: depth plane disagrees with the PnP pose; PnP kept", marker_id)
        side_px = float(np.mean(np.linalg.norm(corners - np.roll(corners, -1, axis=0), axis=1)))
        covariance = _covariance(
            position,
            rotation,
            side_px,
            float(camera_matrix[0, 0]),
            plane if refined else None,
            cfg.corner_noise_px,
            cfg.registration_error_px,
        )
        ambiguous = resolution.ambiguous and not refined  # a depth-refined normal settles it
        x0, y0 = corners.min(axis=0)
        x1, y1 = corners.max(axis=0)
        return MarkerPose(
            marker_id=marker_id,
            rotation=rotation,
            position_m=np.asarray(position, float),
            covariance=covariance,
            confidence=_confidence(resolution.chosen.reprojection_rms_px, refined, ambiguous),
            bbox_px=(float(x0), float(y0), float(x1 - x0), float(y1 - y0)),
            corners_px=corners.astype(float),
            depth_refined=refined,
            ambiguous=ambiguous,
        )
