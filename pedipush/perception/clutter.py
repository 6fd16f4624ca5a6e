"""Clutter segmentation: robot removal, voxel grid, DBSCAN, stair-aligned boxes, static check."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from pedipush.perception.boxes import stair_aligned_box
from pedipush.perception.cloud import dbscan, voxel_down_counted
from pedipush.perception.settings import PerceptionConfig
from pedipush.world.geometry import FloatArray, OrientedBox, rot2
from pedipush.world.objects import MovablePrimitive
from pedipush.world.staircase import Staircase

log = logging.getLogger(__name__)
POST_M = 0.08  # laterally narrower clusters are parts of a larger object (objects are ≥ 10 cm)
#: a cluster splits where its top height steps by at least this between neighbouring strips (m;
#: two objects side by side, less than the smallest object height)
HEIGHT_STEP_SPLIT_M = 0.06
#: clusters thinner than this (m) along or across are slivers of a wall or riser face
MIN_CLUSTER_WIDTH_M = 0.035
#: a cluster whose lowest points float this far above its support is no object resting there (m)
MAX_SUPPORT_GAP_M = 0.10
#: a cluster with more than this share of its points within 2 robot margins of a link is the robot
ROBOT_SHARE = 0.5


@dataclass(frozen=True)
class Cluster:
    """One clutter cluster of a frame: its (downsampled) points, stair-aligned box, movability hint."""

    points: FloatArray  # (M, 3) odom
    box: OrientedBox
    step_index: int  # tread it rests on (0 = ground)
    static: bool  # larger than the robot can push
    reason: str = ""
    primitives: tuple[MovablePrimitive, ...] = field(default_factory=tuple)


@dataclass(frozen=True)
class ClutterStats:
    candidates: int = 0
    robot_points: int = 0
    robot_clusters: int = 0
    tiny_clusters: int = 0
    unsupported_clusters: int = 0
    wall_clusters: int = 0  # behind a wall's plane: depth noise and veils of the wall itself


def robot_distance(points: FloatArray, robot: npt.ArrayLike | None) -> FloatArray:
    """Distance (N,) from points to the robot: (K, 3) link points or (K, 2, 3) link segments."""
    if robot is None:
        return np.full(len(points), np.inf)
    r = np.asarray(robot, dtype=np.float64)
    if r.size == 0:
        return np.full(len(points), np.inf)
    if r.ndim == 2 and r.shape[1] == 3:
        r = np.stack([r, r], axis=1)
    if r.ndim != 3 or r.shape[1:] != (2, 3):
        raise ValueError(f"robot points must be (K, 3) or (K, 2, 3), got {r.shape}")
    a, b = r[:, 0], r[:, 1]  # (K, 3)
    ab = b - a
    L2 = np.maximum((ab**2).sum(axis=1), 1e-12)
    ap = points[:, None, :] - a[None]  # (N, K, 3)
    t = np.clip((ap * ab[None]).sum(axis=2) / L2, 0.0, 1.0)
    d = np.linalg.norm(ap - t[..., None] * ab[None], axis=2)
    return d.min(axis=1)


#: thinner clusters along a wall are remnants of it (objects are ≥ 10 cm)
WALL_SLIVER_M = 0.06
#: a cluster laterally thinner than WALL_SLIVER_M that runs farther than this along the stairs is
#: a piece of a wall wherever it stands (an object rests on one tread, ≤ 0.35 m deep, and a view
#: of its side face also shows its front): a wall the estimate does not know (yet), or one past
#: the first riser, where the tread columns do not reach
WALL_SLAB_LENGTH_M = 0.4


def behind_wall(box: OrientedBox, stair: Staircase | None, step_index: int, margin_m: float = 0.01) -> bool:
    """A remnant of a wall rather than an object: a slab (thin and long along the stairs, see
    WALL_SLAB_LENGTH_M) anywhere, or the box's centre lies past a walled side's
    plane (within ``margin_m`` of it; nothing stands in or behind a wall), or the box is a
    sliver (laterally thinner than WALL_SLIVER_M) along the wall (its far side within 2
    ``margin_m`` of the plane: the wall-tread corner, where neither plane claims the points)."""
    half = float(box.size[1]) / 2
    if 2 * half < WALL_SLIVER_M and float(box.size[0]) > WALL_SLAB_LENGTH_M:
        return True
    if stair is None or step_index < 1 or not (stair.wall_left or stair.wall_right):
        return False
    y = float(stair.to_stair(box.center[None, :])[0, 1])
    lo, hi = stair.lateral_extent(step_index)
    thin = 2 * half < WALL_SLIVER_M
    left = stair.wall_left and (y > hi - margin_m or (thin and y + half > hi - 2 * margin_m))
    right = stair.wall_right and (y < lo + margin_m or (thin and y - half < lo + 2 * margin_m))
    return bool(left or right)


def _in_wall_band(points: FloatArray, stair: Staircase | None, band_m: float) -> npt.NDArray[np.bool_]:
    """Points beside the staircase's treads within ``band_m`` of a wall's plane or past it: the
    wall's own points the labeller left (its plane estimate a little off in this frame). An
    object pressed against the wall loses at most that sliver of its wall side."""
    out = np.zeros(len(points), dtype=bool)
    if stair is None or not (stair.wall_left or stair.wall_right) or len(points) == 0:
        return out
    c, s = math.cos(stair.yaw), math.sin(stair.yaw)
    dx, dy = points[:, 0] - stair.origin[0], points[:, 1] - stair.origin[1]
    y = dy * c - dx * s  # stair frame, elementwise (no BLAS thread pool for a 2×2 rotation)
    lo, hi = stair.lateral_extent(1)  # a walled side's extent is the wall plane on every tread
    alongside = dx * c + dy * s > 0.0
    if stair.wall_left:
        out |= alongside & (y > hi - band_m)
    if stair.wall_right:
        out |= alongside & (y < lo + band_m)
    return out


def _tread_column(points: FloatArray, stair: Staircase | None) -> npt.NDArray[np.int64]:
    if stair is None or len(points) == 0:
        return np.zeros(len(points), dtype=np.int64)
    x = ((points[:, :2] - stair.origin[:2]) @ rot2(stair.yaw))[:, 0]
    k = np.floor(x / stair.run_m).astype(np.int64) + 1
    k = np.maximum(k, 0)
    if stair.total_steps is not None:
        k = np.minimum(k, stair.total_steps)
    return k


def _lane(box: OrientedBox, stair: Staircase) -> tuple[float, float]:
    c = (box.center[:2] - stair.origin[:2]) @ rot2(stair.yaw)
    return float(c[1] - box.size[1] / 2), float(c[1] + box.size[1] / 2)


def _merge_lanes(
    clusters: list[Cluster],
    stair: Staircase | None,
    ground_z: float,
    sensor_z: float | None,
    cfg: PerceptionConfig,
) -> list[Cluster]:
    """Merge clusters on one tread that share a lateral lane.

    A tread is one object deep (runs are 0.25–0.35 m), so two clusters on the same tread whose
    lateral extents overlap by more than half of the narrower one are parts of one object —
    e.g. the near and far bars of a hollow frame, split by its empty middle.
    """
    if stair is None or len(clusters) < 2:
        return clusters
    out = list(clusters)
    merged = True
    while merged:
        merged = False
        for i in range(len(out)):
            for j in range(i + 1, len(out)):
                a, b = out[i], out[j]
                if a.step_index != b.step_index or a.step_index == 0:
                    continue
                (a0, a1), (b0, b1) = _lane(a.box, stair), _lane(b.box, stair)
                overlap, narrow = min(a1, b1) - max(a0, b0), min(a1 - a0, b1 - b0)
                # a post narrower than any object (a hollow frame's bar split off at its
                # hidden corner) joins the cluster it nearly touches
                if overlap > 0.5 * narrow or (narrow < POST_M and overlap > 0.0):
                    pts = np.vstack([a.points, b.points])
                    box, k, _ = stair_aligned_box(pts, stair, ground_z, sensor_z)
                    big = bool((box.size > np.array(cfg.robot_capability)).any())
                    reason = f"larger than the robot can push ({np.round(box.size, 2).tolist()})" if big else ""
                    out[i] = Cluster(points=pts, box=box, step_index=k, static=big, reason=reason)
                    del out[j]
                    merged = True
                    break
            if merged:
                break
    return out


def _split_at_height_step(cp: FloatArray, stair: Staircase | None, bin_m: float = 0.02, w: int = 5) -> list[FloatArray]:
    """Split where the top height along the step (max z per 2 cm stair-y bin) steps by > 6 cm
    between the medians of the ``w`` bins on either side (10 cm of cluster each; a single
    sparse bin's dip does not count): two objects of different heights side by side."""
    if stair is None:
        return [cp]
    y = ((cp[:, :2] - stair.origin[:2]) @ rot2(stair.yaw))[:, 1]
    b = ((y - y.min()) / bin_m).astype(np.int64)
    top = np.full(int(b.max()) + 1, np.nan)
    np.fmax.at(top, b, cp[:, 2])
    if len(top) < 2 * w:
        return [cp]
    fill = np.maximum.accumulate(np.where(np.isnan(top), 0, np.arange(len(top))))
    top = top[fill]  # empty bins take the previous bin's height (bin 0 is never empty)
    cuts = np.arange(w, len(top) - w + 1)
    step = np.array([abs(np.median(top[k - w : k]) - np.median(top[k : k + w])) for k in cuts])
    if step.max() < HEIGHT_STEP_SPLIT_M:
        return [cp]
    cut = y.min() + int(cuts[int(np.argmax(step))]) * bin_m
    return [cp[y < cut], cp[y >= cut]]


def _split_oversized(
    cp: FloatArray, stair: Staircase | None, ground_z: float, sensor_z: float | None, cfg: PerceptionConfig
) -> list[FloatArray]:
    """A cluster larger than the robot can push may be two objects standing 2–4 cm apart
    (DBSCAN joins them): split it where its top height steps (see ``_split_at_height_step``)."""
    if len(cp) < 2 * cfg.min_cluster_points:
        return [cp]
    box, _, _ = stair_aligned_box(cp, stair, ground_z, sensor_z)
    if not (box.size > np.array(cfg.robot_capability)).any():
        return [cp]
    parts = _split_at_height_step(cp, stair)
    if len(parts) > 1:
        log.debug("oversized cluster %s split at a height step", np.round(box.size, 2).tolist())
    return parts


def segment_clutter(
    points: FloatArray,
    stair: Staircase | None,
    ground_z: float,
    robot: npt.ArrayLike | None,
    cfg: PerceptionConfig,
    sensor_z: float | None = None,
) -> tuple[list[Cluster], ClutterStats]:
    """Clusters of clutter-candidate points (odom, already without stair/ground/wall points)."""
    if len(points) == 0:
        return [], ClutterStats()
    points = points[~_in_wall_band(points, stair, cfg.surface_tol_m)]
    pts = voxel_down_counted(points, cfg.clutter_voxel_m, cfg.min_voxel_points)
    dist = robot_distance(pts, robot)
    near = dist < cfg.robot_margin_m
    keep = ~near
    kept = pts[keep]
    labels = np.full(len(kept), -1, dtype=np.int64)
    # objects rest inside one tread's depth: cluster each tread column (stair x) separately so
    # that objects on consecutive steps never merge
    col = _tread_column(kept, stair)
    for k in np.unique(col):
        sel = np.flatnonzero(col == k)
        col_lab = dbscan(kept[sel], cfg.dbscan_eps_m, cfg.dbscan_min_points)
        ok = col_lab >= 0
        labels[sel[ok]] = col_lab[ok] + (labels.max() + 1)
    near_pts = pts[near]
    out: list[Cluster] = []
    n_robot = n_tiny = n_unsup = n_wall = 0
    groups = [kept[labels == lab] for lab in range(int(labels.max()) + 1 if len(labels) else 0)]
    groups = [g for cp in groups for g in _split_oversized(cp, stair, ground_z, sensor_z, cfg)]
    for cp in groups:
        if len(cp) < cfg.min_cluster_points:
            n_tiny += 1
            continue
        if len(near_pts):
            # a cluster that hugs the robot (more than half of its points within 2 margins) is
            # part of a leg or the body seen past the removed core
            close = robot_distance(cp, robot) < 2 * cfg.robot_margin_m
            if close.mean() > ROBOT_SHARE:
                n_robot += 1
                continue
        box, k, gap = stair_aligned_box(cp, stair, ground_z, sensor_z)
        if box.size[2] < cfg.min_cluster_height_m or min(box.size[0], box.size[1]) < MIN_CLUSTER_WIDTH_M:
            # flat noise, or a sliver of a wall / riser face left over by the labeller
            n_tiny += 1
            continue
        if behind_wall(box, stair, k):
            n_wall += 1
            continue
        if gap > MAX_SUPPORT_GAP_M:
            n_unsup += 1
            log.debug("cluster at %s floats %.2f m above its support", np.round(box.center, 2), gap)
            continue
        cap = np.array(cfg.robot_capability)
        big = bool((box.size > cap).any())
        reason = (
            (f"larger than the robot can push ({np.round(box.size, 2).tolist()} > {list(cfg.robot_capability)})")
            if big
            else ""
        )
        out.append(Cluster(points=cp, box=box, step_index=k, static=big, reason=reason))
    out = _merge_lanes(out, stair, ground_z, sensor_z, cfg)
    stats = ClutterStats(
        candidates=len(points),
        robot_points=int(near.sum()),
        robot_clusters=n_robot,
        tiny_clusters=n_tiny,
        unsupported_clusters=n_unsup,
        wall_clusters=n_wall,
    )
    return out, stats
