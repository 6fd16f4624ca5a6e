"""Point-cloud conditioning: validity filtering, voxel downsampling and normals (open3d)."""

from __future__ import annotations

import logging

import numpy as np
import numpy.typing as npt
import open3d as o3d

from pedipush.world.geometry import FloatArray

log = logging.getLogger(__name__)


def valid_mask(
    points: npt.ArrayLike, sensor_xyz: FloatArray | None, min_range_m: float, max_range_m: float
) -> npt.NDArray[np.bool_]:
    """Finite points within [min, max] range of the sensor (all finite ones when it is unknown)."""
    p = np.asarray(points, dtype=np.float64)
    if sensor_xyz is None:
        return np.asarray(np.isfinite(p).all(axis=1))
    d = p - sensor_xyz
    d2 = np.einsum("ij,ij->i", d, d)  # NaN compares False below
    return np.asarray((d2 >= min_range_m**2) & (d2 <= max_range_m**2))


def to_o3d(points: FloatArray) -> o3d.geometry.PointCloud:
    pc = o3d.geometry.PointCloud()
    pc.points = o3d.utility.Vector3dVector(np.ascontiguousarray(points, dtype=np.float64))
    return pc


def voxel_down(points: FloatArray, voxel_m: float) -> FloatArray:
    """Voxel-grid downsample (centroid per voxel)."""
    if len(points) == 0:
        return np.zeros((0, 3))
    return np.asarray(to_o3d(points).voxel_down_sample(voxel_m).points)


def normals(points: FloatArray, radius_m: float, max_nn: int = 16, viewpoint: FloatArray | None = None) -> FloatArray:
    """Unit normals (N, 3) from local PCA (open3d), oriented toward ``viewpoint`` when given."""
    if len(points) == 0:
        return np.zeros((0, 3))
    pc = to_o3d(points)
    pc.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=radius_m, max_nn=max_nn))
    n = np.asarray(pc.normals)
    if viewpoint is not None:
        flip = ((viewpoint - points) * n).sum(axis=1) < 0
        n[flip] *= -1
    return n


def dbscan(points: FloatArray, eps_m: float, min_points: int) -> npt.NDArray[np.int64]:
    """DBSCAN labels (open3d; -1 = noise)."""
    if len(points) == 0:
        return np.zeros(0, dtype=np.int64)
    return np.asarray(to_o3d(points).cluster_dbscan(eps=eps_m, min_points=min_points), dtype=np.int64)


def voxel_down_counted(points: FloatArray, voxel_m: float, min_count: int) -> FloatArray:
    """Voxel centroids of voxels holding at least ``min_count`` points.

    Sparse voxels are mostly stereo "flying pixels" smeared along the rays behind object
    silhouettes; a real surface fills its voxels with several pixels each.
    """
    if len(points) == 0:
        return np.zeros((0, 3))
    keys = np.floor(points / voxel_m).astype(np.int64)
    keys -= keys.min(axis=0)
    dims = keys.max(axis=0) + 1
    flat = (keys[:, 0] * dims[1] + keys[:, 1]) * dims[2] + keys[:, 2]
    _, inv, counts = np.unique(flat, return_inverse=True, return_counts=True)
    sums = np.column_stack([np.bincount(inv, weights=points[:, i]) for i in range(3)])
    cent = sums / counts[:, None]
    return cent[counts >= min_count]


def sensor_axes(sensor_pose: FloatArray) -> tuple[int, int]:
    """(forward, up) sensor axes: x/z (body convention) or, for an optical frame, z/−y."""
    return (0, 2) if abs(sensor_pose[2, 0]) <= 0.9 else (2, 1)


def bottom_slope(points: FloatArray, sensor_pose: FloatArray, stride: int = 16) -> float | None:
    """The image's lower border as a vertical ray slope (up / forward, sensor frame), from the
    frame's own points (the lowest 0.5 %): no intrinsics needed. None without enough points."""
    fwd, up = sensor_axes(sensor_pose)
    d = (points[::stride] - sensor_pose[:3, 3]) @ sensor_pose[:3, :3]
    ok = d[:, fwd] > 0.05
    if ok.sum() < 50:
        return None
    sl = d[ok, up] / d[ok, fwd]
    if up == 1:  # optical frames: y points down
        sl = -sl
    k = int(0.005 * len(sl))
    return float(np.partition(sl, k)[k])
