"""Tracking input (a detected cluster: box + points) and the stair-aligned box of a cloud."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pedipush.world import MovablePrimitive, OrientedBox, Staircase
from pedipush.world.geometry import FloatArray, rot2

MIN_SIZE_M = 0.01
#: a cloud whose lowest point is within this of a tread is extended down to the tread
TREAD_SNAP_M = 0.08
#: extents are taken between these quantiles (depth noise and stray points inflate min/max)
TRIM_QUANTILE = 0.005


@dataclass(frozen=True)
class Detection:
    """One clutter cluster of a perception cycle: its stair-aligned box and points (odom).

    Optional perception hints: ``static`` (larger than the robot can push, with ``reason``)
    and the cluster's movable ``primitives`` for its current box.
    """

    box: OrientedBox
    points: FloatArray
    static: bool = False
    reason: str = ""
    primitives: tuple[MovablePrimitive, ...] = ()

    def __post_init__(self) -> None:
        pts = np.asarray(self.points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise ValueError(f"detection points must have shape (N, 3), got {pts.shape}")
        object.__setattr__(self, "points", pts)

    @classmethod
    def from_cluster(cls, cluster: object) -> Detection:
        """Adapt a perception cluster (``pedipush.perception.clutter.Cluster``: ``box``,
        ``points``, ``static``, ``reason``, ``primitives``) without importing perception."""
        box = getattr(cluster, "box", None)
        pts = getattr(cluster, "points", None)
        if not isinstance(box, OrientedBox) or pts is None:
            raise TypeError(f"{type(cluster).__name__} has no OrientedBox 'box' and 'points'")
        return cls(box=box, points=np.asarray(pts, dtype=np.float64),
                   static=bool(getattr(cluster, "static", False)),
                   reason=str(getattr(cluster, "reason", "")),
                   primitives=tuple(getattr(cluster, "primitives", ())))


def detections_from_clusters(clusters: Iterable[object]) -> list[Detection]:
    """``Detection.from_cluster`` for each cluster of a perception result."""
    return [Detection.from_cluster(c) for c in clusters]


def stair_box(points: npt.ArrayLike, staircase: Staircase | None, yaw: float = 0.0) -> OrientedBox:
    """Yaw-locked box of ``points`` (N, 3) in the stair frame.

    Extents run between the TRIM_QUANTILE quantiles of the points. The box's yaw is the
    staircase's (``yaw`` when there is none). Its bottom is extended down
    to the tread under the box when the lowest point is within TREAD_SNAP_M above it (a camera
    never sees an object's bottom face).
    """
    p = np.atleast_2d(np.asarray(points, dtype=np.float64))
    if len(p) == 0:
        raise ValueError("cannot fit a box to an empty cloud")
    if staircase is not None:
        yaw = staircase.yaw
    local = np.column_stack([p[:, :2] @ rot2(yaw), p[:, 2]])  # along the box axes
    q = TRIM_QUANTILE if len(p) >= 200 else 0.0
    lo, hi = np.quantile(local, [q, 1 - q], axis=0)
    centre_local = (lo + hi) / 2
    centre_xy = rot2(yaw) @ centre_local[:2]
    if staircase is not None:
        x_stair = float(staircase.to_stair([[centre_xy[0], centre_xy[1], lo[2]]])[0, 0])
        tread_z = staircase.tread_height(staircase.tread_index_at(x_stair))
        if 0.0 <= lo[2] - tread_z <= TREAD_SNAP_M:
            lo[2] = tread_z
    size = np.maximum(hi - lo, MIN_SIZE_M)
    centre = np.array([centre_xy[0], centre_xy[1], (lo[2] + hi[2]) / 2])
    return OrientedBox(centre, size, yaw)


def union_box(a: OrientedBox, b: OrientedBox) -> OrientedBox:
    """Smallest box with ``a``'s yaw holding both boxes (their corners)."""
    pts = np.vstack([a.corners(), b.corners()])
    local = pts[:, :2] @ rot2(a.yaw)
    lo = np.array([local[:, 0].min(), local[:, 1].min(), pts[:, 2].min()])
    hi = np.array([local[:, 0].max(), local[:, 1].max(), pts[:, 2].max()])
    c_xy = rot2(a.yaw) @ ((lo[:2] + hi[:2]) / 2)
    return OrientedBox(np.array([c_xy[0], c_xy[1], (lo[2] + hi[2]) / 2]), hi - lo, a.yaw)
