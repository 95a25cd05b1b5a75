"""Open3D point clouds with normals and FPFH features (Rusu et al. 2009), the registration's input.

Seed 001 computes the template's normals, then "the surface curvature variations with a Fast
Point Feature Histogram (FPFH)"; Open3D implements the same descriptor as PCL (33 bins).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from services.vision.open3d_loader import o3d


@dataclass(frozen=True)
class FeatureConfig:
    """``voxel_m`` [m]: the grid both clouds are downsampled to; ``normal_radius_m`` [m] and
    ``feature_radius_m`` [m]: the neighbourhoods of the normals and of the FPFH histograms."""

    voxel_m: float = 0.005
    normal_radius_m: float = 0.015
    feature_radius_m: float = 0.03
    normal_max_neighbours: int = 30
    feature_max_neighbours: int = 100


def as_cloud(points_m: np.ndarray, normals: np.ndarray | None = None) -> Any:
    """An ``open3d.geometry.PointCloud`` of ``points_m`` (N, 3) [m] (and ``normals`` (N, 3))."""
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.ascontiguousarray(points_m, np.float64)))
    if normals is not None:
        cloud.normals = o3d.utility.Vector3dVector(np.ascontiguousarray(normals, np.float64))
    return cloud


def estimate_normals(cloud: Any, config: FeatureConfig, viewpoint_m: np.ndarray | None = None) -> Any:
    """Normals of ``cloud`` (in place) from its neighbours within ``normal_radius_m``, turned to
    face ``viewpoint_m`` (3,) [m, the cloud's frame] when given (a camera sees the outside)."""
    cloud.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(config.normal_radius_m, config.normal_max_neighbours))
    if viewpoint_m is not None:
        cloud.orient_normals_towards_camera_location(np.asarray(viewpoint_m, np.float64))
    return cloud


def fpfh(cloud: Any, config: FeatureConfig) -> Any:
    """FPFH features (33, N) of a cloud that has normals."""
    search = o3d.geometry.KDTreeSearchParamHybrid(config.feature_radius_m, config.feature_max_neighbours)
    # the stub lists ``indices`` as required; Open3D 0.20 defaults it to every point
    return o3d.pipelines.registration.compute_fpfh_feature(cloud, search)  # type: ignore[call-arg]


def scene_cloud(points_m: np.ndarray, config: FeatureConfig) -> Any:
    """The seen cloud, ready to register against: downsampled to ``voxel_m``, normals facing the
    camera (the optical frame's origin). ``points_m`` (N, 3) [m, optical frame]."""
    cloud = as_cloud(points_m).voxel_down_sample(config.voxel_m)
    return estimate_normals(cloud, config, viewpoint_m=np.zeros(3))


def template_cloud(points_m: np.ndarray, normals: np.ndarray, config: FeatureConfig) -> Any:
    """The template, downsampled to ``voxel_m`` with its recorded (outward) normals kept."""
    cloud = as_cloud(points_m, normals).voxel_down_sample(config.voxel_m)
    cloud.normalize_normals()
    return cloud
