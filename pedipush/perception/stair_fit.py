"""Stair side-profile fit: tread levels, riser planes, rise/run, yaw refinement, extents, walls."""

from __future__ import annotations

import itertools
import logging
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pedipush.perception.settings import PerceptionConfig
from pedipush.perception.stairs import SideObservation, StairMeasurement, _peaks, median1d, percentile1d
from pedipush.world.geometry import FloatArray

log = logging.getLogger(__name__)

BoolArray = npt.NDArray[np.bool_]


@dataclass
class _Riser:
    u: float
    v_lo: float
    v_hi: float
    z_lo: float
    z_hi: float
    idx: npt.NDArray[np.int64]  # indices of its points
    index: int = 0
    sigma: float = 0.0  # stereo depth noise at the riser's range


def _z_extent(v: FloatArray, z: FloatArray, bin_m: float = 0.1) -> tuple[float, float]:
    """Height extent of a riser: the median over 10 cm lateral strips of each strip's 4–96 %
    range, so a wall's end face (same plane, much taller) or an object in front of part of the
    riser does not stretch it."""
    b = ((v - v.min()) / bin_m).astype(np.int64)
    order = np.lexsort((z, b))
    bs, zs = b[order], z[order]
    starts = np.concatenate(([0], np.flatnonzero(bs[1:] != bs[:-1]) + 1))
    counts = np.diff(np.append(starts, len(bs)))
    ok = counts >= 5
    if not ok.any():
        z4, z96 = percentile1d(z, (4, 96))
        return z4, z96
    st, n = starts[ok], counts[ok]
    lo = zs[st + np.floor(0.04 * (n - 1)).astype(np.int64)]
    hi = zs[st + np.ceil(0.96 * (n - 1)).astype(np.int64)]
    return median1d(lo), median1d(hi)


def _risers(
    u: FloatArray,
    v: FloatArray,
    z: FloatArray,
    cand: BoolArray,
    cfg: PerceptionConfig,
    sigma: FloatArray | None = None,
) -> list[_Riser]:
    """Riser planes: peaks of the along-stair histogram of camera-facing vertical points.

    Each plane's position is refined by re-centred medians over a window of 2.5 σ of the
    stereo noise at its range (far risers are thick), never narrower than 3.5 cm.
    """
    out: list[_Riser] = []
    ci = np.flatnonzero(cand)
    uc = u[ci]
    for pu in _peaks(uc, 0.01, cfg.min_tread_points / 2, 0.6 * cfg.run_range_m[0]):
        sel = np.flatnonzero(np.abs(uc - pu) < 0.035)
        if len(sel) < 8:
            continue
        sig = median1d(sigma[ci[sel]]) if sigma is not None else 0.0
        half = max(0.035, 2.5 * sig)
        for _ in range(3):
            pu = median1d(uc[sel])
            sel2 = np.flatnonzero(np.abs(uc - pu) < half)
            if len(sel2) < 8:
                break
            sel = sel2
        m = ci[sel]
        vv, zz = v[m], z[m]
        z_lo, z_hi = _z_extent(vv, zz)
        v_lo, v_hi = percentile1d(vv, (1, 99))
        out.append(
            _Riser(
                median1d(u[m]),
                v_lo,
                v_hi,
                z_lo,
                z_hi,
                m,
                sigma=sig,
            )
        )
    if out:
        span = float(np.median([r.v_hi - r.v_lo for r in out]))
        out = [r for r in out if r.v_hi - r.v_lo >= max(0.3, 0.45 * span)]
    return out


def _fit_rise(levels: list[tuple[float, int]], risers: list[_Riser], z0: float, cfg: PerceptionConfig) -> float | None:
    """Rise that explains the most levels (z0 + i·rise) and riser spans; None when no candidate."""
    lo, hi = cfg.rise_range_m
    cands: list[float] = []
    zs = [z0] + [z for z, _ in levels]
    for a in range(len(zs)):
        for b in range(a + 1, len(zs)):
            d = abs(zs[b] - zs[a])
            cands += [d / k for k in range(1, 6) if lo <= d / k <= hi]
    cands += [r.z_hi - r.z_lo + 0.015 for r in risers if lo <= r.z_hi - r.z_lo + 0.015 <= hi]
    # consecutive risers' mid-heights differ by one rise (robust to their shrunk extents)
    mids = [0.5 * (r.z_lo + r.z_hi) for r in sorted(risers, key=lambda r: r.u)]
    cands += [b - a for a, b in itertools.pairwise(mids) if lo <= b - a <= hi]
    best, best_score = None, 0.0
    for r in cands:
        score = 0.0
        for z, n in levels:
            i = round((z - z0) / r)
            if i >= 1 and abs(z - z0 - i * r) < 0.015:
                score += math.sqrt(n)
        for rs in risers:
            mid = 0.5 * (rs.z_lo + rs.z_hi)
            i = round((mid - z0) / r + 0.5)
            if i >= 1 and abs(mid - z0 - (i - 0.5) * r) < 0.03 and rs.z_hi - rs.z_lo < r + 0.03:
                score += math.sqrt(float(len(rs.idx)))
        if score > best_score * 1.02 or (best is not None and score > 0.98 * best_score and r > best):
            best, best_score = r, max(score, best_score)
    return best


def _one_per_index(risers: list[_Riser], cfg: PerceptionConfig | None = None) -> list[_Riser]:
    """One riser per step index, sorted by index.

    Where several planes claim one index (an object's front face stands on the tread in front
    of the true riser), keep the combination whose planes lie best on one line u = u0 + i·run
    (risers are equally spaced); with a single index, the laterally widest plane.
    """
    groups: dict[int, list[_Riser]] = {}
    for r in risers:
        groups.setdefault(r.index, []).append(r)
    if all(len(g) == 1 for g in groups.values()):
        return sorted(risers, key=lambda r: r.index)
    keys = sorted(groups)
    widest = [max(groups[k], key=lambda r: r.v_hi - r.v_lo) for k in keys]
    if len(keys) < 2:
        return widest
    lo, hi = cfg.run_range_m if cfg is not None else (0.15, 0.45)
    best, best_score = widest, math.inf
    for combo in itertools.islice(itertools.product(*(groups[k] for k in keys)), 256):
        i = np.array([r.index for r in combo], dtype=float)
        uu = np.array([r.u for r in combo])
        b, a = np.polyfit(i, uu, 1)
        if not lo <= b <= hi:
            continue
        score = float(np.abs(uu - a - b * i).max()) - 1e-3 * sum(r.v_hi - r.v_lo for r in combo)
        if score < best_score:
            best, best_score = list(combo), score
    return best


def _wlsq(i: FloatArray, y: FloatArray, w: FloatArray) -> tuple[float, float, float]:
    """Weighted line fit y = a + b·i → (a, b, σ_b)."""
    W = w.sum()
    im, ym = (w * i).sum() / W, (w * y).sum() / W
    sii = (w * (i - im) ** 2).sum()
    b = float((w * (i - im) * (y - ym)).sum() / sii)
    a = float(ym - b * im)
    res = y - a - b * i
    dof = max(len(i) - 2, 1)
    s2 = float((w * res**2).sum() / W) * len(i) / dof
    return a, b, math.sqrt(s2 / (sii / W * len(i)) + 1e-12)


def _slope(p: FloatArray, sensor_pose: FloatArray) -> float:
    """Vertical ray slope of odom point ``p`` in the sensor frame (see ``cloud.bottom_slope``)."""
    from pedipush.perception.cloud import sensor_axes

    fwd, up = sensor_axes(sensor_pose)
    d = sensor_pose[:3, :3].T @ (p - sensor_pose[:3, 3])
    if d[fwd] <= 1e-6:
        return -math.inf
    sl = float(d[up] / d[fwd])
    return -sl if up == 1 else sl  # optical frames: y points down


def _in_view(p: FloatArray, sensor_pose: FloatArray | None, hfov_deg: float, bottom_slope: float | None = None) -> bool:
    """``p`` lies inside the horizontal field of view (4° margin) and, when ``bottom_slope`` is
    known, 3° above the image's lower border (close up, the border cuts the treads short)."""
    if sensor_pose is None:
        return True
    if bottom_slope is not None and _slope(p, sensor_pose) < bottom_slope + 0.05:
        return False
    fwd = sensor_pose[:3, 0].copy()
    # the camera optical axis may be the sensor x (body convention) or z (optical); use the
    # horizontal direction of whichever is more horizontal
    if abs(fwd[2]) > 0.9:
        fwd = sensor_pose[:3, 2].copy()
    fwd[2] = 0.0
    d = p - sensor_pose[:3, 3]
    d[2] = 0.0
    if np.linalg.norm(fwd) < 1e-6 or np.linalg.norm(d) < 1e-6:
        return False
    ang = math.acos(float(np.clip(fwd @ d / np.linalg.norm(fwd) / np.linalg.norm(d), -1, 1)))
    return math.degrees(ang) < hfov_deg / 2 - 4.0


def fit_profile(
    pts: FloatArray,
    nrm: FloatArray,
    horiz_m: BoolArray,
    vert_m: BoolArray,
    yaw: float,
    sensor_pose: FloatArray | None,
    cfg: PerceptionConfig,
    prior: StairMeasurement | None,
    ground_z: float | None,
    bottom_slope: float | None = None,
) -> StairMeasurement | None:
    z = pts[:, 2]
    sig: dict[str, float] = {}
    sigma = None
    if sensor_pose is not None:
        d = pts - sensor_pose[:3, 3]
        sigma = cfg.depth_noise_coeff * np.einsum("ij,ij->i", d, d)
    for _ in range(3):
        c, s = math.cos(yaw), math.sin(yaw)
        u = pts[:, 0] * c + pts[:, 1] * s
        v = -pts[:, 0] * s + pts[:, 1] * c
        nu = nrm[:, 0] * c + nrm[:, 1] * s
        risers = _risers(u, v, z, vert_m & (np.abs(nu) > 0.85), cfg, sigma)
        if len(risers) < 1:
            break
        du = np.concatenate([u[r.idx] - median1d(u[r.idx]) for r in risers])
        dv = np.concatenate([v[r.idx] - median1d(v[r.idx]) for r in risers])
        keep = np.abs(du) < 0.03
        if keep.sum() < 10:
            break
        b = float((du[keep] * dv[keep]).sum() / (dv[keep] ** 2).sum())
        res = du[keep] - b * dv[keep]
        sig["yaw"] = max(float(np.std(res) / math.sqrt((dv[keep] ** 2).sum())), 0.003)
        yaw -= math.atan(b)
        if abs(b) < 1e-4:
            break
    c, s = math.cos(yaw), math.sin(yaw)
    u = pts[:, 0] * c + pts[:, 1] * s
    v = -pts[:, 0] * s + pts[:, 1] * c
    nu = nrm[:, 0] * c + nrm[:, 1] * s
    risers = _risers(u, v, z, vert_m & (np.abs(nu) > 0.85), cfg, sigma)
    levels: list[tuple[float, int]] = []
    for pz in _peaks(z[horiz_m], 0.01, cfg.min_tread_points, 0.06):
        m = horiz_m & (np.abs(z - pz) < 0.02)
        levels.append((median1d(z[m]), int(m.sum())))
    levels.sort()
    if ground_z is not None:
        z0 = float(ground_z)
    elif prior is not None:
        z0 = prior.ground_z
    elif levels:
        z0 = levels[0][0]
    else:
        return None
    if risers and min(r.z_lo for r in risers) < z0 - 0.06 and ground_z is None:
        z0 = min(r.z_lo for r in risers) - 0.01
    treads = [(zz, n) for zz, n in levels if zz > z0 + 0.05]
    ground_n = sum(n for zz, n in levels if abs(zz - z0) <= 0.05)
    rise = prior.rise_m if prior is not None else _fit_rise(treads, risers, z0, cfg)
    if rise is None:
        log.debug("stairs: no rise candidate from levels %s", levels)
        return None
    # tread levels with an index → weighted fit of (z0, rise)
    idx, zv, wv = [0.0], [z0], [1e4 if ground_z is not None else float(min(max(ground_n, 1), 300))]
    level_of: dict[int, float] = {}
    for zz, n in treads:
        i = round((zz - z0) / rise)
        if i >= 1 and abs(zz - z0 - i * rise) < 0.02 and i not in level_of:
            level_of[i] = zz
            idx.append(float(i))
            zv.append(zz)
            wv.append(float(min(n, 300)))
    if log.isEnabledFor(logging.DEBUG):
        log.debug("stairs: riser candidates %s", [(round(r.u, 3), round(r.z_lo, 3), round(r.z_hi, 3)) for r in risers])
    for r in risers:
        r.index = round((0.5 * (r.z_lo + r.z_hi) - z0) / rise + 0.5)
    risers = [
        r
        for r in risers
        if r.index >= 1 and r.z_lo > z0 + (r.index - 1) * rise - 0.04 and r.z_hi < z0 + r.index * rise + 0.04
    ]
    risers = _one_per_index(risers, cfg)
    if len(level_of) >= 1:
        a, b, sb = _wlsq(np.array(idx), np.array(zv), np.array(wv))
        if cfg.rise_range_m[0] <= b <= cfg.rise_range_m[1]:
            z0 = a if ground_z is None else z0
            rise = b if len(level_of) + (1 if ground_n > 0 or ground_z is not None else 0) >= 2 else rise
            sig["rise"] = max(sb, 0.002)
    steps_seen = max([r.index for r in risers] + list(level_of) + [0])
    if steps_seen < (1 if prior is not None else 2) or (not risers and not level_of):
        log.debug("stairs: only %d step(s) seen", steps_seen)
        return None
    # riser planes → (u0, run)
    run = math.nan
    if len(risers) >= 2:
        ri = np.array([r.index - 1.0 for r in risers])
        ru = np.array([r.u for r in risers])
        w = np.array([float(min(len(r.idx), 300)) / max(r.sigma, 0.005) ** 2 for r in risers])
        for _ in range(2):
            a, b, sb = _wlsq(ri, ru, w)
            bad = np.abs(ru - a - b * ri) > 0.04
            if not bad.any() or (~bad).sum() < 2 or len(np.unique(ri[~bad])) < 2:
                break
            ri, ru, w = ri[~bad], ru[~bad], w[~bad]
        if cfg.run_range_m[0] <= b <= cfg.run_range_m[1]:
            run, u0 = b, a
            sig["run"] = max(sb, 0.003)
    if log.isEnabledFor(logging.DEBUG):
        log.debug(
            "stairs: yaw %.2f° risers %s levels %s z0 %.3f rise %.3f",
            math.degrees(yaw),
            [(round(r.u, 3), r.index, round(r.z_lo, 2), round(r.z_hi, 2)) for r in risers],
            level_of,
            z0,
            rise,
        )
    if math.isnan(run):
        run_use = prior.run_m if prior is not None and not math.isnan(prior.run_m) else math.nan
        if risers and not math.isnan(run_use):
            u0 = float(np.mean([r.u - (r.index - 1) * run_use for r in risers]))
        elif prior is not None:
            u0 = float(prior.origin[0] * c + prior.origin[1] * s)
        else:
            log.debug("stairs: run not measurable from %d riser(s)", len(risers))
            return None
        run_fit = run_use
    else:
        run_fit = run
    from pedipush.perception.stair_sides import measure_sides

    return measure_sides(
        pts,
        nrm,
        u,
        v,
        z,
        yaw,
        z0,
        rise,
        run,
        run_fit,
        u0,
        level_of,
        risers,
        steps_seen,
        sensor_pose,
        cfg,
        prior,
        sig,
        bottom_slope,
    )


__all__ = ["SideObservation", "StairMeasurement", "_Riser", "_fit_rise", "_in_view", "fit_profile"]
