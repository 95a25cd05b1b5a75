"""The can detector: SIFT matches to the learned model, RANSAC-PnP, a check against the label,
and the position refined with the depth priors (table plane, cylinder of the can's radius).

    detector = CanDetector().fit(load_can_model("out/can_model.npz"))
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
from services.vision.textured.depth_prior import align_axis, refine_with_depth
from services.vision.textured.detection import CanDetection, FrameResult
from services.vision.textured.features import RatioMatcher, extract, make_sift
from services.vision.textured.frame_check import frame_problem
from services.vision.textured.label_search import search_yaw
from services.vision.textured.model import CanFeatureModel
from services.vision.textured.outline import Box, clip_box, grow_box, in_box, outline_box
from services.vision.textured.pose_covariance import (
    plane_axial_variance,
    pnp_rotation_covariance,
    position_covariance,
    tabletop_rotation_covariance,
)
from services.vision.textured.proposals import propose_windows
from services.vision.textured.tabletop import find_tabletop_cans
from services.vision.textured.verify import verify_label

log = logging.getLogger("surrogate.vision.can")


class CanDetector:
    """Finds the can of a :class:`~services.vision.textured.model.CanFeatureModel` in RGB-D frames.

    Parameters (stored as given; :meth:`fit` takes the model):

    - ``ratio``, ``window_ratio``: Lowe's ratio test in the whole-frame pass and in a search
      window (a looser window test, 0.9, was tried: the extra false matches cost recall);
    - ``reprojection_px``: the RANSAC inlier threshold [px]; ``min_inliers`` for a hypothesis;
    - ``min_label_score``: the worst cell correlation with the label (:mod:`.verify`) a PnP
      hypothesis must reach; ``min_tabletop_label_score`` the same for a tabletop candidate,
      stricter because its yaw search tries 81 poses;
    - ``max_hypotheses``: RANSAC rounds per window (each removes the last hypothesis' matches, so
      a rejected look-alike does not hide the can);
    - ``max_depth_shift_m``: how far [m] the depth priors may move PnP's position before the
      hypothesis is refused;
    - ``max_windows``: how many windows the whole-frame pass proposes (:mod:`.proposals`);
      ``window_can_height_px`` the height [px] the can is enlarged to in a window (at most 3x);
    - ``max_tabletop_candidates``: how many depth candidates (:mod:`.tabletop`) are searched;
    - ``label_blur_px``: σ [px] of a Gaussian blur of the image the label check sees
      (against the camera's colour noise; 0: the image as it is; SIFT always sees the image as
      it is);
    - ``feature_blur_px``: σ [px] of a Gaussian blur of the image SIFT sees (0: none);
    - ``seed``: of RANSAC and the plane fits (results are deterministic).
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
        label_blur_px: float = 0.0,
        feature_blur_px: float = 0.0,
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
        self.label_blur_px = label_blur_px
        self.feature_blur_px = feature_blur_px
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
        checked = gray if self.label_blur_px <= 0 else cv2.GaussianBlur(gray, (0, 0), self.label_blur_px)
        if self.feature_blur_px > 0:
            gray = cv2.GaussianBlur(gray, (0, 0), self.feature_blur_px)
        if search_box is not None:
            _x, _y, _w, h = search_box
            windows = [(clip_box(search_box, intrinsics.width, intrinsics.height), float(h) / 1.6)]
        else:
            windows = self._propose(gray, intrinsics)
        reasons: list[str] = []
        for box, can_height_px in windows:
            detection, why = self._detect_in_window(gray, checked, depth, intrinsics, box, can_height_px)
            if detection is not None:
                return FrameResult((detection,))
            reasons.append(f"window {box}: {why}")
        # few features: cans standing on a plane in the depth, turned to match the label
        region = (
            None if search_box is None else clip_box(grow_box(search_box, 0.5), intrinsics.width, intrinsics.height)
        )
        detection, why = self._detect_on_tabletop(checked, depth, intrinsics, region)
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
            box = self._outline_box(rotation, candidate.centre, intrinsics)
            covariance = np.zeros((6, 6))
            covariance[:3, :3] = position_covariance(candidate.fit, plane_axial_variance(candidate.plane))
            covariance[3:, 3:] = tabletop_rotation_covariance(rotation)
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

    def _detect_in_window(self, gray, checked, depth, intrinsics, box: Box, can_height_px: float):
        """The best verified detection inside ``box`` (features from ``gray``, the label checked on
        ``checked``), or ``(None, why not)``."""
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
            hyp_box = self._outline_box(rotation, tvec.ravel(), intrinsics)
            detection, reason = self._assess(
                checked, depth, intrinsics, rotation, rvec, tvec, points, pixels, inliers, hyp_box
            )
            if detection is not None and (best is None or detection.confidence > best.confidence):
                best = detection
            if reason is not None:
                reasons.append(reason)
            keep = ~in_box(pixels, hyp_box, grow=0.15)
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
        refined = refine_with_depth(
            depth, intrinsics, rotation, t, box, m.radius_m, m.height_m, self.max_depth_shift_m, self.seed
        )
        if isinstance(refined, str):
            return None, refined
        position, axis, position_cov, prior = refined
        rotation = align_axis(rotation, axis)
        covariance = np.zeros((6, 6))
        covariance[:3, :3] = position_cov
        covariance[3:, 3:] = pnp_rotation_covariance(inlier_points, pixels[inliers], rvec, tvec, intrinsics.matrix())
        confidence = float(np.clip(check.score, 0, 1) * (1 - np.exp(-len(inliers) / 15.0)))
        return (
            CanDetection(
                m.object_id, position, rotation, covariance, confidence, box, len(inliers), check.score, prior
            ),
            None,
        )

    def _outline_box(self, rotation: np.ndarray, t: np.ndarray, intrinsics: Intrinsics) -> Box:
        return outline_box(rotation, t, intrinsics, self.model_.radius_m, self.model_.height_m)
