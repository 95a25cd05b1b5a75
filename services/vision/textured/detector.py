"""The can detector: SIFT matches to the learned model, RANSAC-PnP, a check against the label,
and the position refined with the depth priors (table plane, cylinder of the can's radius).

    detector = CanDetector().fit(load_can_model("models/can.npz"))
    result = detector.detect(rgb, depth, intrinsics)      # FrameResult
    for can in result.detections: can.position_m, can.covariance, can.box_xywh

A frame that cannot be used (wrong size or encoding, no depth) gives an empty result whose
``reason`` says why (also logged), never an exception.
"""

from __future__ import annotations

import logging

import cv2
import numpy as np

from services.sim.camera import Intrinsics
from services.vision.textured.cylinder import closest_point_on_line_to_ray, fit_cylinder_axis, fit_plane, lift
from services.vision.textured.detection import CanDetection, FrameResult
from services.vision.textured.features import RatioMatcher, extract, make_sift
from services.vision.textured.frame_check import frame_problem
from services.vision.textured.label_search import search_yaw
from services.vision.textured.model import CanFeatureModel
from services.vision.textured.proposals import propose_windows
from services.vision.textured.tabletop import find_tabletop_cans
from services.vision.textured.verify import verify_label

log = logging.getLogger("surrogate.vision.can")

Box = tuple[int, int, int, int]
TABLETOP_TILT_SIGMA_RAD = np.deg2rad(1.0)
TABLETOP_YAW_SIGMA_RAD = np.deg2rad(2.0)
"""Nominal rotation uncertainty of a tabletop detection (plane normal; 1° label search step)."""


class CanDetector:
    """Finds the can of a :class:`~services.vision.textured.model.CanFeatureModel` in RGB-D frames.

    Parameters: ``ratio`` of Lowe's test in the whole-frame pass, ``window_ratio`` in a search
    window (fewer false matches there, so a looser test keeps more correct ones); ``reprojection_px`` the RANSAC inlier threshold [px];
    ``min_inliers`` for a pose hypothesis; ``min_label_score`` the smallest per-cell correlation
    with the label (:mod:`.verify`) a hypothesis must reach; ``max_hypotheses`` how many RANSAC
    rounds a frame gets (each round removes the matches of the last hypothesis, so a rejected
    look-alike does not hide the can); ``max_depth_shift_m`` how far the depth priors may move
    PnP's position before the hypothesis is refused; ``seed`` of RANSAC (results are deterministic).
    """

    def __init__(
        self,
        ratio: float = 0.8,
        window_ratio: float = 0.8,
        reprojection_px: float = 3.0,
        min_inliers: int = 7,
        min_label_score: float = 0.5,
        max_hypotheses: int = 3,
        max_depth_shift_m: float = 0.12,
        max_windows: int = 3,
        max_tabletop_candidates: int = 4,
        min_tabletop_label_score: float = 0.6,
        window_can_height_px: float = 200.0,
        seed: int = 0,
    ) -> None:
        self.ratio = ratio
        self.window_ratio = window_ratio
        self.reprojection_px = reprojection_px
        self.min_inliers = min_inliers
        self.min_label_score = min_label_score
        self.max_hypotheses = max_hypotheses
        self.max_depth_shift_m = max_depth_shift_m
        self.max_windows = max_windows
        self.max_tabletop_candidates = max_tabletop_candidates
        self.min_tabletop_label_score = min_tabletop_label_score
        self.window_can_height_px = window_can_height_px
        self.seed = seed

    def fit(self, model: CanFeatureModel) -> CanDetector:
        """Take the learned model (descriptors, 3-D points, label); returns ``self``."""
        if len(model.descriptors) < self.min_inliers:
            raise ValueError(
                f"the can model has {len(model.descriptors)} features, expected at least {self.min_inliers}"
            )
        self.model_ = model
        self.matcher_ = RatioMatcher(model.descriptors, self.ratio, model.points_can)
        self.window_matcher_ = RatioMatcher(model.descriptors, self.window_ratio, model.points_can)
        self.sift_ = make_sift(model.contrast_threshold)
        self.label_gray_ = cv2.cvtColor(model.label_rgb, cv2.COLOR_RGB2GRAY)
        return self

    # -- the pipeline ------------------------------------------------------------------------
    def detect(
        self,
        rgb: np.ndarray,
        depth: np.ndarray,
        intrinsics: Intrinsics | None,
        search_box: Box | None = None,
        expected_can_height_px: float | None = None,
    ) -> FrameResult:
        """Detect the can in ``rgb`` (uint8, (H, W, 3)) with metric z-``depth`` (float, (H, W) [m];
        NaN or 0 where missing); only inside ``search_box`` ``(x, y, w, h)`` [px] if given (the
        crop is enlarged so that a can of ``expected_can_height_px`` [px], by default the box's
        height over 1.6, appears as large as in the learned views)."""
        problem = frame_problem(rgb, depth, intrinsics)
        if problem is not None:
            log.warning("can detector: frame refused: %s", problem)
            return FrameResult.empty(problem, refused=True)
        assert intrinsics is not None
        gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
        if search_box is not None:
            _x, _y, _w, h = search_box
            windows = [(_clip_box(search_box, intrinsics.width, intrinsics.height), float(h) / 1.6)]
        else:
            windows = self._propose(gray, intrinsics)
        reasons: list[str] = []
        for box, can_height_px in windows:
            detection, why = self._detect_in_window(gray, depth, intrinsics, box, can_height_px)
            if detection is not None:
                return FrameResult((detection,))
            reasons.append(f"window {box}: {why}")
        # few features: cans standing on a plane in the depth, turned to match the label
        region = None if search_box is None else _clip_box(_grow(search_box, 0.5), intrinsics.width, intrinsics.height)
        detection, why = self._detect_on_tabletop(gray, depth, intrinsics, region)
        if detection is not None:
            return FrameResult((detection,))
        reasons.append(f"tabletop: {why}")
        reason = "; ".join(reasons)
        log.debug("can detector: nothing reported: %s", reason)
        return FrameResult.empty(reason)

    def _detect_on_tabletop(self, gray, depth, intrinsics, region):
        """The nearest tabletop candidate whose label matches, or ``(None, why not)``."""
        m = self.model_
        candidates = find_tabletop_cans(depth, intrinsics, m.radius_m, m.height_m, region, seed=self.seed)
        if not candidates:
            return None, "no can-sized object on a plane in the depth"
        scores = []
        for candidate in candidates[: self.max_tabletop_candidates]:
            axis = candidate.plane.normal
            rotation, check = search_yaw(
                gray, self.label_gray_, axis, candidate.centre, intrinsics.matrix(), m.radius_m, m.height_m
            )
            scores.append(check.score)
            if check.score < self.min_tabletop_label_score:
                continue
            box = self._outline_box(rotation, candidate.centre, intrinsics.matrix(), intrinsics)
            axial_var = candidate.plane.rms_m**2 / candidate.plane.n_inliers + 0.001**2
            covariance = np.zeros((6, 6))
            covariance[:3, :3] = (
                candidate.fit.lateral_covariance + axial_var * np.outer(axis, axis) + 0.0005**2 * np.eye(3)
            )
            covariance[3:, 3:] = np.diag([TABLETOP_TILT_SIGMA_RAD**2] * 2 + [TABLETOP_YAW_SIGMA_RAD**2])
            confidence = float(np.clip(check.score, 0, 1) * 0.9)
            return CanDetection(
                m.object_id,
                candidate.centre,
                rotation,
                covariance,
                confidence,
                box,
                0,
                check.score,
                "table+cylinder+label",
            ), None
        best = max(scores)
        return (
            None,
            f"{len(candidates)} can-sized objects, none matches the label (best worst-cell correlation {best:.2f} < {self.min_tabletop_label_score})",
        )

    def _propose(self, gray: np.ndarray, intrinsics: Intrinsics) -> list[tuple[Box, float]]:
        keypoints = extract(self.sift_, gray)
        query_index, model_index = self.matcher_.match(keypoints)
        return propose_windows(
            keypoints.pixels[query_index],
            keypoints.sizes[query_index],
            self.model_.feature_sizes_m[model_index],
            intrinsics.fx,
            self.model_.height_m,
            (intrinsics.width, intrinsics.height),
            max_windows=self.max_windows,
        )

    def _detect_in_window(self, gray, depth, intrinsics, box: Box, can_height_px: float):
        """The best verified detection inside ``box``, or ``(None, why not)``."""
        x, y, w, h = box
        scale = float(np.clip(self.window_can_height_px / max(can_height_px, 1.0), 1.0, 3.0))
        crop = gray[y : y + h, x : x + w]
        if scale > 1.0:
            crop = cv2.resize(crop, None, fx=scale, fy=scale, interpolation=cv2.INTER_CUBIC)
        keypoints = extract(self.sift_, crop, scale=scale, offset_px=(x, y))
        query_index, model_index = self.window_matcher_.match(keypoints)
        pixels = keypoints.pixels[query_index]
        points = self.model_.points_can[model_index]
        k = intrinsics.matrix()
        reasons: list[str] = []
        best: CanDetection | None = None
        for _ in range(self.max_hypotheses):
            if len(pixels) < self.min_inliers:
                reasons.append(f"{len(pixels)} matches left, expected at least {self.min_inliers}")
                break
            hypothesis = self._ransac(points, pixels, k)
            if hypothesis is None:
                reasons.append("no RANSAC pose with enough inliers")
                break
            rvec, tvec, inliers = hypothesis
            rotation = cv2.Rodrigues(rvec)[0]
            hyp_box = self._outline_box(rotation, tvec.ravel(), k, intrinsics)
            detection, reason = self._assess(
                gray, depth, intrinsics, rotation, rvec, tvec, points, pixels, inliers, hyp_box
            )
            if detection is not None and (best is None or detection.confidence > best.confidence):
                best = detection
            if reason is not None:
                reasons.append(reason)
            keep = ~_in_box(pixels, hyp_box, grow=0.15)
            keep[inliers] = False
            pixels, points = pixels[keep], points[keep]
        return best, "; ".join(reasons)

    def _ransac(self, points: np.ndarray, pixels: np.ndarray, k: np.ndarray):
        cv2.setRNGSeed(self.seed)
        try:
            ok, rvec, tvec, inliers = cv2.solvePnPRansac(
                points.astype(np.float64),
                pixels.astype(np.float64),
                k,
                None,
                iterationsCount=1000,
                reprojectionError=self.reprojection_px,
                confidence=0.999,
                flags=cv2.SOLVEPNP_AP3P,
            )
        except cv2.error as exc:  # degenerate samples (all points on one line, say)
            log.debug("can detector: RANSAC failed: %s", exc)
            return None
        if not ok or inliers is None or len(inliers) < self.min_inliers:
            return None
        inliers = inliers.ravel()
        rvec, tvec = cv2.solvePnPRefineLM(points[inliers], pixels[inliers].astype(np.float64), k, None, rvec, tvec)
        return rvec, tvec, inliers

    def _assess(self, gray, depth, intrinsics, rotation, rvec, tvec, points, pixels, inliers, box):
        """A detection from one RANSAC hypothesis, or ``(None, why not)``."""
        m = self.model_
        t = tvec.ravel()
        if not 0.1 < t[2] < 4.0:
            return None, f"pose hypothesis {t[2]:.2f} m in front of the camera, expected 0.1-4 m"
        # the inliers must lie on the side that faces the camera
        inlier_points = points[inliers]
        normals = np.column_stack([inlier_points[:, :2], np.zeros(len(inliers))])
        camera_in_can = -rotation.T @ t
        facing = np.mean(np.sum(normals * (camera_in_can - inlier_points), axis=1) > 0)
        if facing < 0.8:
            return None, f"only {100 * facing:.0f} % of the inliers face the camera"
        check = verify_label(gray, self.label_gray_, rotation, t, intrinsics.matrix(), m.radius_m, m.height_m)
        if check.score < self.min_label_score:
            return None, f"label check failed (worst cell correlation {check.score:.2f} < {self.min_label_score})"
        refined = self._refine_with_depth(depth, intrinsics, rotation, t, box)
        if isinstance(refined, str):
            return None, refined
        position, axis, position_cov, prior = refined
        rotation = _align_axis(rotation, axis)
        covariance = np.zeros((6, 6))
        covariance[:3, :3] = position_cov
        covariance[3:, 3:] = _pnp_rotation_covariance(inlier_points, pixels[inliers], rvec, tvec, intrinsics.matrix())
        confidence = float(np.clip(check.score, 0, 1) * (1 - np.exp(-len(inliers) / 15.0)))
        return (
            CanDetection(
                m.object_id, position, rotation, covariance, confidence, box, len(inliers), check.score, prior
            ),
            None,
        )

    def _refine_with_depth(self, depth, intrinsics, rotation, t, box):
        """``(position (3,), axis (3,), covariance (3, 3), prior)`` from the depth, or why not."""
        m = self.model_
        k = intrinsics
        outline = _outline_mask(rotation, t, k, m.radius_m, m.height_m)
        side = cv2.erode(outline, np.ones((5, 5), np.uint8))
        valid = np.isfinite(depth) & (depth > 0)
        ys, xs = np.nonzero(side.astype(bool) & valid & (np.abs(depth - t[2]) < 0.15))
        if len(xs) < 15:
            return f"{len(xs)} valid depth points on the can, expected at least 15"
        can_points = lift(depth, np.column_stack([xs, ys]), k.fx, k.fy, k.cx, k.cy)
        pnp_axis = rotation[:, 2]
        bottom = t - pnp_axis * m.height_m / 2
        # the table around the can's foot
        x, y, w, h = box
        ring = np.zeros_like(outline)
        ring[max(y + h // 2, 0) : min(y + h + h // 2, k.height), max(x - w, 0) : min(x + 2 * w, k.width)] = 1
        ring[cv2.dilate(outline, np.ones((7, 7), np.uint8)).astype(bool)] = 0
        ys, xs = np.nonzero(ring.astype(bool) & valid)
        plane = None
        if len(xs) >= 20:
            table_points = lift(depth, np.column_stack([xs, ys]), k.fx, k.fy, k.cx, k.cy)
            table_points = table_points[np.linalg.norm(table_points - bottom, axis=1) < 0.25]
            plane = fit_plane(table_points, seed=self.seed)
        axis, prior = pnp_axis, "cylinder"
        if plane is not None:
            normal = plane.normal if plane.normal @ pnp_axis > 0 else -plane.normal
            height_above = float(normal @ t - (plane.offset_m if plane.normal @ pnp_axis > 0 else -plane.offset_m))
            if normal @ pnp_axis > np.cos(np.deg2rad(20)) and abs(height_above - m.height_m / 2) < 0.04:
                axis, prior = normal, "table+cylinder"
            else:
                plane = None
        # start the cylinder on the far side of the measured surface, one radius deep
        surface = np.median(can_points, axis=0)
        ray = surface / np.linalg.norm(surface)
        start = surface + m.radius_m * (ray - (ray @ axis) * axis) / max(
            np.linalg.norm(ray - (ray @ axis) * axis), 1e-9
        )
        fit = fit_cylinder_axis(can_points, axis, m.radius_m, start)
        if fit is None:
            return "the cylinder did not fit the depth points on the can"
        if plane is not None:
            offset = plane.offset_m if plane.normal @ pnp_axis > 0 else -plane.offset_m
            # the axis meets the table at its foot; the centre is half a can above it
            s = (offset - axis @ fit.axis_point) / float(axis @ axis)
            position = fit.axis_point + (s + m.height_m / 2) * axis
            axial_var = plane.rms_m**2 / plane.n_inliers + 0.001**2
        else:
            position = closest_point_on_line_to_ray(fit.axis_point, axis, t)
            axial_var = 0.005**2
        if np.linalg.norm(position - t) > self.max_depth_shift_m:
            return f"depth moved the PnP position by {np.linalg.norm(position - t):.3f} m, more than {self.max_depth_shift_m} m"
        covariance = fit.lateral_covariance + axial_var * np.outer(axis, axis) + (0.0005**2) * np.eye(3)
        return position, axis, covariance, prior

    def _outline_box(self, rotation: np.ndarray, t: np.ndarray, k: np.ndarray, intrinsics: Intrinsics) -> Box:
        uv = can_outline_pixels(rotation, t, k, self.model_.radius_m, self.model_.height_m)
        x0, y0 = np.floor(uv.min(axis=0)).astype(int)
        x1, y1 = np.ceil(uv.max(axis=0)).astype(int)
        return _clip_box((int(x0), int(y0), int(x1 - x0 + 1), int(y1 - y0 + 1)), intrinsics.width, intrinsics.height)


def can_outline_pixels(rotation: np.ndarray, t: np.ndarray, k: np.ndarray, radius: float, height: float) -> np.ndarray:
    """Pixels (72, 2) of the can's top and bottom rims at the pose ``rotation``, ``t``."""
    phi = np.linspace(0, 2 * np.pi, 36, endpoint=False)
    rim = np.column_stack([radius * np.cos(phi), radius * np.sin(phi)])
    corners = np.vstack([np.column_stack([rim, np.full(36, z)]) for z in (-height / 2, height / 2)])
    cam = corners @ rotation.T + t
    cam[:, 2] = np.maximum(cam[:, 2], 1e-3)
    return (cam[:, :2] / cam[:, 2:3]) * [k[0, 0], k[1, 1]] + [k[0, 2], k[1, 2]]


def _outline_mask(
    rotation: np.ndarray, t: np.ndarray, intrinsics: Intrinsics, radius: float, height: float
) -> np.ndarray:
    uv = can_outline_pixels(rotation, t, intrinsics.matrix(), radius, height)
    mask = np.zeros((intrinsics.height, intrinsics.width), np.uint8)
    hull = cv2.convexHull(np.round(uv).astype(np.int32))
    cv2.fillConvexPoly(mask, hull, 1)
    return mask


def _clip_box(box: Box, width: int, height: int) -> Box:
    x, y, w, h = box
    x0, y0 = max(int(x), 0), max(int(y), 0)
    x1, y1 = min(int(x + w), width), min(int(y + h), height)
    return x0, y0, max(x1 - x0, 1), max(y1 - y0, 1)


def _grow(box: Box, fraction: float) -> Box:
    x, y, w, h = box
    return int(x - fraction * w), int(y - fraction * h), int(w * (1 + 2 * fraction)), int(h * (1 + 2 * fraction))


def _in_box(pixels: np.ndarray, box: Box, grow: float) -> np.ndarray:
    x, y, w, h = box
    gx, gy = grow * w, grow * h
    return (
        (pixels[:, 0] >= x - gx)
        & (pixels[:, 0] <= x + w + gx)
        & (pixels[:, 1] >= y - gy)
        & (pixels[:, 1] <= y + h + gy)
    )


def _align_axis(rotation: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """``rotation`` turned by the smallest rotation that takes its z column onto ``axis`` (3,)."""
    z = rotation[:, 2]
    v = np.cross(z, axis)
    s, c = np.linalg.norm(v), float(z @ axis)
    if s < 1e-12:
        return rotation
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    turn = np.eye(3) + vx + vx @ vx * ((1 - c) / s**2)
    return turn @ rotation


def _pnp_rotation_covariance(points, pixels, rvec, tvec, k) -> np.ndarray:
    """Covariance (3, 3) [rad²] of the PnP rotation vector, ``σ² (JᵀJ)⁻¹`` over the inliers."""
    projected, jacobian = cv2.projectPoints(points, rvec, tvec, k, None)
    residual = (projected.reshape(-1, 2) - pixels).ravel()
    j = jacobian[:, :6]
    dof = max(len(residual) - 6, 1)
    sigma2 = float(residual @ residual) / dof
    cov = sigma2 * np.linalg.pinv(j.T @ j)
    return cov[:3, :3]
