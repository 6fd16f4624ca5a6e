"""ICP merge of a new cluster into an object's cloud (open3d), seeded with the predicted pose."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import open3d as o3d

from pedipush.tracking.settings import TrackingConfig
from pedipush.world.geometry import FloatArray

log = logging.getLogger(__name__)

#: ICP needs at least this many points in both clouds
MIN_ICP_POINTS = 10
#: ICP stops when fitness and RMSE change relatively by less than this
ICP_RELATIVE_CONVERGENCE = 1e-4
#: the model's normals from this many neighbours (within two ICP voxels)
ICP_NORMAL_NN = 10
#: a correction's yaw is kept when the constrained directions span the plane (singular values of
#: their horizontal parts above this)
YAW_RANK_TOL = 0.3

_reg = o3d.pipelines.registration


@dataclass(frozen=True)
class MergeResult:
    """``cloud``: the merged, voxel-capped cloud (odom). ``accepted``: ICP passed its checks;
    when it did not, ``cloud`` is the new cluster alone (the object's model is reset)."""

    cloud: FloatArray
    accepted: bool
    fitness: float
    rmse_m: float
    correction: FloatArray  # (3,) translation ICP added on top of the seed (odom)


def _pcd(points: FloatArray) -> o3d.geometry.PointCloud:
    return o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.ascontiguousarray(points)))


def yaw_only(transform: FloatArray, pivot: npt.ArrayLike) -> FloatArray:
    """Project a rigid transform onto a rotation about z through ``pivot`` + a translation.

    Objects rest on treads: only their yaw and position change. The pivot (the cloud's
    centroid) keeps where ``transform`` moves it, so dropping roll/pitch does not swing the
    object about a far-away origin.
    """
    c = np.asarray(pivot, dtype=np.float64)
    yaw = math.atan2(transform[1, 0], transform[0, 0])
    out = np.eye(4)
    cy, sy = math.cos(yaw), math.sin(yaw)
    out[:2, :2] = [[cy, -sy], [sy, cy]]
    moved = transform[:3, :3] @ c + transform[:3, 3]
    out[:3, 3] = moved - out[:3, :3] @ c
    return out


def voxel_cap(points: FloatArray, voxel_m: float, max_points: int) -> FloatArray:
    """Voxel-downsample, then keep an even stride of at most ``max_points`` points."""
    if len(points) == 0:
        return points
    p = np.asarray(_pcd(points).voxel_down_sample(voxel_m).points)
    if len(p) > max_points:
        idx = np.linspace(0, len(p) - 1, max_points).astype(np.int64)
        p = p[idx]
    return p


def merge_cloud(
    model: npt.ArrayLike, new_points: npt.ArrayLike, seed_translation: npt.ArrayLike, cfg: TrackingConfig
) -> MergeResult:
    """Register ``new_points`` against the object's ``model`` cloud moved by the seed.

    Source = the new partial view, target = the (more complete) model translated by
    ``seed_translation`` (the predicted displacement; boxes are symmetric, so an unseeded ICP
    may slide a box face onto the wrong one). Fitness is the share of new points the model
    explains. The accepted transform (projected to yaw + translation) moves the model onto
    the new view; the merged cloud is the new points plus the moved model's points that lie
    where the new view saw nothing (observed regions are replaced, not stacked: stacking
    lets small registration errors thicken the cloud and inflate the box over many updates),
    voxel-capped.
    """
    model_arr = np.asarray(model, dtype=np.float64)
    new_arr = np.asarray(new_points, dtype=np.float64)
    seed = np.asarray(seed_translation, dtype=np.float64)
    if len(model_arr) < MIN_ICP_POINTS or len(new_arr) < MIN_ICP_POINTS:
        return MergeResult(
            voxel_cap(new_arr, cfg.cloud_voxel_m, cfg.cloud_max_points), False, 0.0, float("inf"), np.zeros(3)
        )
    target = _pcd(model_arr + seed).voxel_down_sample(cfg.icp_voxel_m)
    source = _pcd(new_arr).voxel_down_sample(cfg.icp_voxel_m)
    criteria = _reg.ICPConvergenceCriteria(
        max_iteration=cfg.icp_max_iterations,
        relative_fitness=ICP_RELATIVE_CONVERGENCE,
        relative_rmse=ICP_RELATIVE_CONVERGENCE,
    )
    target.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=2 * cfg.icp_voxel_m, max_nn=ICP_NORMAL_NN))
    estimation: _reg.TransformationEstimation
    if cfg.icp_method == "point_to_plane":
        # a robust kernel: the new view's faces the model has not seen yet must not drag it
        estimation = _reg.TransformationEstimationPointToPlane(_reg.TukeyLoss(k=cfg.icp_robust_k_m))
    else:
        estimation = _reg.TransformationEstimationPointToPoint()
    result = _reg.registration_icp(source, target, cfg.icp_max_correspondence_m, np.eye(4), estimation, criteria)
    fitness, rmse = float(result.fitness), float(result.inlier_rmse)
    if fitness < cfg.icp_min_fitness or rmse > cfg.icp_max_rmse_m:
        log.debug(
            "ICP rejected: fitness %.2f (min %.2f), rmse %.4f (max %.4f)",
            fitness,
            cfg.icp_min_fitness,
            rmse,
            cfg.icp_max_rmse_m,
        )
        return MergeResult(
            voxel_cap(new_arr, cfg.cloud_voxel_m, cfg.cloud_max_points), False, fitness, rmse, np.zeros(3)
        )
    centroid = model_arr.mean(axis=0) + seed
    model_to_new = constrained(
        yaw_only(np.linalg.inv(np.asarray(result.transformation)), centroid),
        centroid,
        np.asarray(target.normals),
        cfg.icp_min_constraint,
    )
    moved = (model_arr + seed) @ model_to_new[:3, :3].T + model_to_new[:3, 3]
    kept = moved[~near_voxels(moved, new_arr, cfg.cloud_replace_m)]
    merged = voxel_cap(np.vstack([kept, new_arr]), cfg.cloud_voxel_m, cfg.cloud_max_points)
    correction = model_to_new[:3, :3] @ centroid + model_to_new[:3, 3] - centroid
    return MergeResult(merged, True, fitness, rmse, correction)


def near_voxels(points: FloatArray, reference: FloatArray, voxel_m: float) -> npt.NDArray[np.bool_]:
    """Mask of ``points`` whose voxel (edge ``voxel_m``) is, or touches, a voxel of ``reference``."""
    if len(points) == 0 or len(reference) == 0:
        return np.zeros(len(points), dtype=bool)
    lo = np.minimum(points.min(axis=0), reference.min(axis=0)) - 2 * voxel_m
    span = int(np.ceil(float(np.max(np.maximum(points.max(axis=0), reference.max(axis=0)) - lo)) / voxel_m)) + 3

    def keys(p: FloatArray) -> npt.NDArray[np.int64]:
        v = np.floor((p - lo) / voxel_m).astype(np.int64)
        return (v[:, 0] * span + v[:, 1]) * span + v[:, 2]

    ref = np.unique(keys(reference))
    offsets = np.array(
        [(dx * span + dy) * span + dz for dx in (-1, 0, 1) for dy in (-1, 0, 1) for dz in (-1, 0, 1)], dtype=np.int64
    )
    occupied = np.unique((ref[:, None] + offsets[None, :]).ravel())
    return np.isin(keys(points), occupied, assume_unique=False)


def constrained(transform: FloatArray, pivot: FloatArray, normals: FloatArray, min_share: float) -> FloatArray:
    """Keep only the well-constrained part of a yaw + translation correction.

    A face constrains ICP only along its normal: a view of one face (or of a top and a front
    face) lets ICP slide freely along them, and the slide accumulates in the merged cloud.
    With H = mean(n nᵀ) over the model's normals, the correction's translation (at the pivot)
    is kept along eigenvectors of H whose eigenvalue (share of the normals) is at least
    ``min_share``; yaw is kept only when both horizontal directions are constrained.
    """
    if len(normals) == 0:
        return np.eye(4)
    h = normals.T @ normals / len(normals)
    vals, vecs = np.linalg.eigh(h)
    c = transform[:3, :3] @ pivot + transform[:3, 3] - pivot
    keep = vecs[:, vals >= min_share]
    c_kept = keep @ (keep.T @ c)
    horiz = vecs[:2, vals >= min_share]  # horizontal parts of the constrained directions
    yaw_ok = horiz.shape[1] >= 2 and np.linalg.matrix_rank(horiz, tol=YAW_RANK_TOL) == 2
    out = np.eye(4)
    if yaw_ok:
        out[:3, :3] = transform[:3, :3]
    out[:3, 3] = pivot + c_kept - out[:3, :3] @ pivot
    return out
