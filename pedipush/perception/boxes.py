"""The stair-aligned box of a point cluster (perception's clusters and tracking's merged clouds)."""

from __future__ import annotations

import numpy as np

from pedipush.perception.stats import median1d, percentile1d
from pedipush.world.geometry import FloatArray, OrientedBox, rot2
from pedipush.world.staircase import Staircase

#: a cluster's lowest points lie within this of its 10th height percentile (m); their median
#: position picks the tread it stands on, which must hold it within SUPPORT_LATERAL_SLACK_M
LOWEST_BAND_M = 0.02
LOWEST_PCT = 10.0
SUPPORT_LATERAL_SLACK_M = 0.05
#: robust extents (percentiles): the bottom gap from the 2nd, along and lateral from the 1st to
#: the 99th, the top from the 99.5th (stray and mixed pixels trimmed)
GAP_PCT = 2.0
EXTENT_PCT = (1.0, 99.0)
TOP_PCT = 99.5
#: the top face's points lie within this of the top (m); its depth is their 10th–90th percentile
TOP_BAND_M = 0.025
TOP_DEPTH_PCT = (90.0, 10.0)
#: the top face is hidden from a camera below the top, or grazing for one less than
#: GRAZING_ABOVE_M above it when the seen top is shallower than GRAZING_TOP_DEPTH_M (m)
GRAZING_ABOVE_M = 0.2
GRAZING_TOP_DEPTH_M = 0.04
#: no box side is thinner than this (m)
MIN_BOX_SIZE_M = 0.02


def support_height(
    stair: Staircase | None, ground_z: float, x_stair: float, y_stair: float, y_center: float | None = None
) -> tuple[int, float]:
    """(tread index, surface z) under a stair-frame point (ground outside the stair).

    With ``y_center`` (the object's lateral centre), a point laterally past the tread's end
    still stands on the tread while that centre is over the tread: an object pushed to an open
    edge overhangs it but rests on it as long as its centre of mass is over the tread (its
    lowest points past the edge are the overhanging side, or pixels smeared down past it).
    """
    if stair is None:
        return 0, ground_z
    k = stair.tread_index_at(x_stair)
    if k == 0:
        return 0, ground_z
    lo, hi = stair.lateral_extent(k)
    on_tread = lo - SUPPORT_LATERAL_SLACK_M <= y_stair <= hi + SUPPORT_LATERAL_SLACK_M
    if not on_tread and (y_center is None or not lo <= y_center <= hi):
        return 0, ground_z
    return k, stair.tread_height(k)


def seen_depth(points: FloatArray, stair: Staircase) -> tuple[float, bool]:
    """What a cluster's own points show of its depth (stair x): their extent (EXTENT_PCT, as
    :func:`stair_aligned_box` measures it before any completion) and whether its top face was
    seen (the top band at least GRAZING_TOP_DEPTH_M deep). A box deeper than that extent was
    completed behind a hidden top: its back is a guess, not a measurement."""
    if len(points) == 0:
        raise ValueError("cannot measure an empty cloud")
    x = (points[:, :2] - stair.origin[:2]) @ rot2(stair.yaw)[:, 0]
    x0, x1 = percentile1d(x, EXTENT_PCT)
    z = points[:, 2]
    top = percentile1d(z, (TOP_PCT,))[0]
    return float(x1 - x0), _top_depth(x, z, top) >= GRAZING_TOP_DEPTH_M


def _top_depth(x: FloatArray, z: FloatArray, top: float) -> float:
    """Depth (stair x, TOP_DEPTH_PCT) of the top face's points: those within TOP_BAND_M of ``top``."""
    top_pts = z > top - TOP_BAND_M
    if top_pts.sum() < 2:
        return 0.0
    t90, t10 = percentile1d(x[top_pts], TOP_DEPTH_PCT)
    return t90 - t10


def stair_aligned_box(
    points: FloatArray,
    stair: Staircase | None,
    ground_z: float | None = None,
    sensor_z: float | None = None,
    yaw: float = 0.0,
    extent_pct: tuple[float, float] = EXTENT_PCT,
) -> tuple[OrientedBox, int, float]:
    """Yaw-locked box of a cluster (N, 3): yaw = stair yaw, extents in the stair frame, bottom on
    the surface under its lowest points (a camera never sees an object's bottom face).

    Returns (box, tread index, gap between the cluster's lowest points and the support).
    Robust extents: ``extent_pct`` percentiles laterally/along (1st–99th: one frame's stray and
    mixed pixels), 99.5th for the top. ``ground_z``
    defaults to the staircase's ground (its origin's z); ``yaw`` is the box's yaw without a
    staircase. With ``sensor_z`` (the camera's height), a box whose top face the camera cannot
    see is completed in depth up to its lateral size, within its tread.
    """
    if len(points) == 0:
        raise ValueError("cannot fit a box to an empty cloud")
    if ground_z is None:
        ground_z = float(stair.origin[2]) if stair is not None else 0.0
    yaw = stair.yaw if stair is not None else yaw
    origin = stair.origin[:2] if stair is not None else np.zeros(2)
    xy = (points[:, :2] - origin) @ rot2(yaw)
    z = points[:, 2]
    z10, z2, top = percentile1d(z, (LOWEST_PCT, GAP_PCT, TOP_PCT))
    lowest = z <= z10 + LOWEST_BAND_M
    x0, x1 = percentile1d(xy[:, 0], extent_pct)
    y0, y1 = percentile1d(xy[:, 1], extent_pct)
    y_mid = (y0 + y1) / 2
    k, sz = support_height(stair, ground_z, median1d(xy[lowest, 0]), median1d(xy[lowest, 1]), y_mid)
    gap = z2 - sz
    top_depth = _top_depth(xy[:, 0], z, top)
    hidden_top = sensor_z is not None and (
        sensor_z < top or (sensor_z < top + GRAZING_ABOVE_M and top_depth < GRAZING_TOP_DEPTH_M)
    )
    if stair is not None and k >= 1 and hidden_top:
        # top face hidden from (or grazing for) a camera below or near its height: only the front
        # face is seen, so complete the depth (stair x) up to the lateral size, within the tread
        back = k * stair.run_m if stair.total_steps != k else x1 + (y1 - y0)
        x1 = max(x1, min(x0 + (y1 - y0), back))
    size = np.maximum(np.array([x1 - x0, y1 - y0, top - sz]), MIN_BOX_SIZE_M)
    c_xy = np.array([(x0 + x1) / 2, (y0 + y1) / 2]) @ rot2(yaw).T + origin
    return OrientedBox(np.array([c_xy[0], c_xy[1], sz + size[2] / 2]), size, yaw), k, gap
