"""Per-point labels (ground, tread, riser, wall, other) against a staircase model."""

from __future__ import annotations

import enum

import numpy as np
import numpy.typing as npt

from pedipush.perception.settings import PerceptionConfig
from pedipush.world.geometry import FloatArray, rot2
from pedipush.world.staircase import Staircase

LabelArray = npt.NDArray[np.int8]


class PointLabel(enum.IntEnum):
    GROUND = 0
    TREAD = 1  # treads and the top landing
    RISER = 2  # risers and the stair's exposed side faces (stair structure)
    WALL = 3
    OTHER = 4  # clutter candidates (objects, robot, noise)
    INVALID = 5  # NaN / out of range; never used by perception


def extrapolated_steps(stair: Staircase) -> int:
    """How many treads the labeller models (the seen ones plus two; the total when known)."""
    return stair.total_steps if stair.total_steps is not None else stair.steps_seen + 6


def lateral_table(stair: Staircase, n: int) -> tuple[FloatArray, FloatArray]:
    """(y_lo, y_hi) per tread index 0..n (index 0: the first tread's extent)."""
    lo, hi = np.empty(n + 1), np.empty(n + 1)
    for i in range(n + 1):
        lo[i], hi[i] = stair.lateral_extent(max(i, 1))
    return lo, hi


def label_points(
    points: FloatArray,
    valid: npt.NDArray[np.bool_],
    stair: Staircase | None,
    ground_z: float | None,
    cfg: PerceptionConfig,
    sensor_xyz: FloatArray | None = None,
) -> LabelArray:
    """Label every point (N, 3) of a frame (INVALID where ``valid`` is False)."""
    labels = np.full(len(points), PointLabel.INVALID, dtype=np.int8)
    idx = np.flatnonzero(valid)
    if len(idx) == 0:
        return labels
    p = points[idx]
    delta = p - sensor_xyz if sensor_xyz is not None else None
    labels[idx] = label_valid(p, delta, stair, ground_z, cfg)
    return labels


def label_valid(
    p: FloatArray, delta: FloatArray | None, stair: Staircase | None, ground_z: float | None, cfg: PerceptionConfig
) -> LabelArray:
    """Labels of valid points ``p`` (M, 3); ``delta`` = p − sensor position (None: unknown).

    Stereo noise σ = coeff·d² lies along the viewing ray, so each surface test gets
    ``surface_tol_m`` plus 2.5 σ times the ray's component along that surface's normal
    (riser: stair x, tread and ground: z, wall: stair y), i.e. 2.5·coeff·d·|Δ_axis|.
    Ground points are settled first; the stair tests run (float32) on the rest near the stairs.
    """
    base = cfg.surface_tol_m
    out = np.full(len(p), PointLabel.OTHER, dtype=np.int8)
    if delta is not None:
        kd = (2.5 * cfg.depth_noise_coeff) * np.sqrt(np.einsum("ij,ij->i", delta, delta))
    else:
        delta = np.ones_like(p)
        kd = np.zeros(len(p))
    gz = ground_z if ground_z is not None else (stair.origin[2] if stair is not None else None)
    rest = np.arange(len(p))
    if gz is not None:
        ground = np.abs(p[:, 2] - gz) < np.minimum(base + kd * np.abs(delta[:, 2]), 0.2)
        out[ground] = PointLabel.GROUND
        rest = np.flatnonzero(~ground)
    if stair is None or len(rest) == 0:
        return out
    n = extrapolated_steps(stair)
    run, rise = stair.run_m, stair.rise_m
    lo, hi = lateral_table(stair, n)
    lo, hi = lo - stair.y_center_m, hi - stair.y_center_m
    x_end = n * run + (stair.top_landing_m if stair.top_landing_m == stair.top_landing_m else 1.0)
    xy = (p[rest, :2] - stair.origin[:2]) @ rot2(stair.yaw)
    near = (xy[:, 0] > -0.3) & (xy[:, 0] < x_end + 0.3) & (xy[:, 1] > lo.min() - 0.4) & (xy[:, 1] < hi.max() + 0.4)
    rest, xy = rest[near], xy[near]
    f32 = np.float32
    x = xy[:, 0].astype(f32)
    y = (xy[:, 1] - stair.y_center_m).astype(f32)
    z = (p[rest, 2] - stair.origin[2]).astype(f32)
    dl = delta[rest].astype(f32)
    kr = kd[rest].astype(f32)
    lo, hi = lo.astype(f32), hi.astype(f32)
    c, s = np.cos(stair.yaw), np.sin(stair.yaw)
    tol_x = np.minimum(base + kr * np.abs(dl[:, 0] * c + dl[:, 1] * s), 0.2)
    tol_y = np.minimum(base + kr * np.abs(dl[:, 1] * c - dl[:, 0] * s), 0.2)
    tol = np.minimum(base + kr * np.abs(dl[:, 2]), 0.2)
    k = np.clip(np.floor(x / run) + 1, 0, n).astype(np.int64)
    lok, hik = lo[k], hi[k]
    inside = (y >= lok - tol_y) & (y <= hik + tol_y)
    # a horizontal surface at tread height m behind riser m is tread m or the landing after it
    m = np.clip(np.rint(z / rise), 1, n).astype(np.int64)
    tread = (inside | (k >= n)) & (np.abs(z - m * rise) < tol) & (x > (m - 1) * run - tol_x) & (m <= k)
    j = np.clip(np.rint(x / run), 0, n - 1).astype(np.int64)  # riser j+1 stands at x = j·run
    riser = (
        (np.abs(x - j * run) < tol_x)
        & (z > j * rise - tol)
        & (z < (j + 1) * rise + tol)
        & (y >= lo[j + 1] - tol_y)
        & (y <= hi[j + 1] + tol_y)
    )
    on_stair_x = (x > -tol_x) & (x < x_end + tol_x)
    side = on_stair_x & (z < k * rise + tol) & ((np.abs(y - lok) < tol_y) | (np.abs(y - hik) < tol_y))
    wall = np.zeros(len(rest), dtype=bool)
    if stair.wall_left:
        wall |= on_stair_x & (y > hik - tol_y) & (y < hik + 0.2)
    if stair.wall_right:
        wall |= on_stair_x & (y < lok + tol_y) & (y > lok - 0.2)
    sub = np.full(len(rest), PointLabel.OTHER, dtype=np.int8)
    sub[wall] = PointLabel.WALL
    sub[side & ~wall] = PointLabel.RISER
    sub[riser] = PointLabel.RISER
    sub[tread] = PointLabel.TREAD
    out[rest] = sub
    return out
