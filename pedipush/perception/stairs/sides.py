"""Per-step lateral extents, wall / open-side detection, width and the centred stair origin."""

from __future__ import annotations

import logging
import math

import numpy as np

from pedipush.perception.settings import PerceptionConfig
from pedipush.perception.stairs.measurement import SideObservation, StairMeasurement
from pedipush.perception.stairs.risers import Riser
from pedipush.perception.stairs.view import in_camera_view
from pedipush.perception.stats import median1d, percentile1d
from pedipush.world.geometry import FloatArray

log = logging.getLogger(__name__)

#: wall candidates: vertical points whose normal is lateral (|cos| above WALL_NORMAL_DOT), from
#: WALL_INSIDE_M inside the step's edge to WALL_OUTSIDE_M past it, WALL_ABOVE_TREAD_M above the
#: tread beside them, from WALL_BEFORE_STAIR_M in front of the first riser (m)
WALL_NORMAL_DOT = 0.8
WALL_INSIDE_M = 0.08
WALL_OUTSIDE_M = 0.30
WALL_ABOVE_TREAD_M = 0.08
WALL_BEFORE_STAIR_M = 0.2
#: a wall has this many candidate points at least, its 95th-percentile height above the tread
#: reaches ``wall_min_height_m`` and it runs this far along the stairs (m)
WALL_MIN_POINTS = 15
WALL_HEIGHT_PCT = 95.0
WALL_MIN_LENGTH_M = 0.4
#: lateral step extents: percentiles of the points (0.5, 99.5), refined by 2 cm bins holding half
#: the median occupied bin's count, once at least EXTENT_MIN_BINS bins are occupied
EXTENT_PCT = (0.5, 99.5)
EXTENT_MIN_BINS = 10
EXTENT_DENSE_FRACTION = 0.5
#: a step's points: within STEP_SURFACE_M of its tread height, STEP_EDGE_INSET_M inside its run
#: (front and back edges mix with risers), the top tread up to TOP_TREAD_REACH_M past its back
#: edge; riser points within RISER_BAND_M of its plane, STEP_SURFACE_M off the treads (m)
STEP_SURFACE_M = 0.02
STEP_EDGE_INSET_M = 0.03
TOP_TREAD_REACH_M = 2.0
RISER_BAND_M = 0.025
MIN_STEP_POINTS = 10
MIN_TREAD_POINTS_FOR_DEPTH = 5
#: the top tread is a landing when its surface (98th percentile) reaches LANDING_PAST_EDGE_M plus
#: LANDING_NOISE_SIGMAS σ of the depth noise past its back edge (m)
LANDING_PCT = 98.0
LANDING_PAST_EDGE_M = 0.1
LANDING_NOISE_SIGMAS = 2.5
#: an open edge measured more than this inside the known staircase's (the prior's) is a cut view (m)
EDGE_NARROWING_TOL_M = 0.06
#: walls run on past the seen steps by this many treads when no landing was seen
WALL_STEPS_PAST_SEEN = 6
#: a point this far in front of a riser belongs to the tread above it for the wall base (m)
WALL_BASE_LOOKAHEAD_M = 0.06
#: 1σ of what one frame could not measure well (m, rad): width with one side, rise, run, yaw
#: without a fit, the origin with (without) a measured run; floor of a measured width's σ
SIGMA_DEFAULT = {"width": 0.05, "rise": 0.01, "run": 0.02, "yaw": 0.02}
SIGMA_ORIGIN_M = (0.01, 0.03)
MIN_WIDTH_SIGMA_M = 0.01


def _wall(
    side: int,
    edge_v: float,
    u: FloatArray,
    v: FloatArray,
    z: FloatArray,
    nv: FloatArray,
    tread_z: FloatArray,
    u_lo: float,
    u_hi: float,
    cfg: PerceptionConfig,
) -> float | None:
    """Wall plane v on ``side`` (+1 left, -1 right) next to ``edge_v``, or None."""
    beyond = side * (v - edge_v)
    m = (np.abs(nv) > WALL_NORMAL_DOT) & (beyond > -WALL_INSIDE_M) & (beyond < WALL_OUTSIDE_M)
    m &= (z - tread_z > WALL_ABOVE_TREAD_M) & (u > u_lo - WALL_BEFORE_STAIR_M) & (u < u_hi)
    log.debug("wall side %+d: %d candidates", side, int(m.sum()))
    if m.sum() < WALL_MIN_POINTS:
        return None
    hz = z[m] - tread_z[m]
    h95 = percentile1d(hz, (WALL_HEIGHT_PCT,))[0]
    if h95 < cfg.wall_min_height_m or np.ptp(u[m]) < WALL_MIN_LENGTH_M:
        log.debug("wall side %+d: height %.2f, length %.2f", side, h95, np.ptp(u[m]))
        return None
    return median1d(v[m])


def _extent(vv: FloatArray, bin_m: float = 0.02) -> tuple[float, float]:
    """Lateral ends of one step's points: the outermost 2 cm bins holding half of the median
    occupied bin's count, extended by the next bin's fill (a percentile of the points follows
    the mixed pixels a tread's silhouette throws a few cm past its edge)."""
    lo, hi = percentile1d(vv, EXTENT_PCT)
    v0 = float(vv.min())
    h = np.bincount(((vv - v0) / bin_m).astype(np.int64)).astype(float)
    occ = h[h > 0]
    if len(occ) < EXTENT_MIN_BINS:
        return lo, hi
    ref = median1d(occ)
    dense = np.flatnonzero(h >= EXTENT_DENSE_FRACTION * ref)
    a, b = int(dense[0]), int(dense[-1])
    e_lo = v0 + a * bin_m - (bin_m * min(h[a - 1] / ref, 1.0) if a > 0 else 0.0)
    e_hi = v0 + (b + 1) * bin_m + (bin_m * min(h[b + 1] / ref, 1.0) if b + 1 < len(h) else 0.0)
    return max(lo, e_lo), min(hi, e_hi)


def _top_step(
    pts: FloatArray,
    x: FloatArray,
    v: FloatArray,
    z: FloatArray,
    h: float,
    v_range: tuple[float, float],
    n: int,
    run: float,
    sensor_pose: FloatArray | None,
    cfg: PerceptionConfig,
) -> int | None:
    """``n`` when tread ``n`` runs on as a landing: its surface reaches (98th percentile) more
    than 10 cm plus 2.5 σ of the stereo depth noise past the tread's back edge. Only points
    3 cm inside its lateral extent count (an open side's face has points at every height)."""
    m = (np.abs(z - h) < STEP_SURFACE_M) & (x > (n - 1) * run + STEP_EDGE_INSET_M) & (x < n * run + TOP_TREAD_REACH_M)
    m &= (v > v_range[0] + STEP_EDGE_INSET_M) & (v < v_range[1] - STEP_EDGE_INSET_M)
    if m.sum() < MIN_STEP_POINTS:
        return None
    sig = 0.0
    if sensor_pose is not None:
        d = float(np.median(np.linalg.norm(pts[m] - sensor_pose[:3, 3], axis=1)))
        sig = cfg.depth_noise_coeff * d * d
    x98 = percentile1d(x[m], (LANDING_PCT,))[0]
    log.debug("top step %d: tread reaches %.3f, back edge %.3f, sigma %.3f", n, x98, n * run, sig)
    return n if x98 > n * run + LANDING_PAST_EDGE_M + LANDING_NOISE_SIGMAS * sig else None


def measure_sides(
    pts: FloatArray,
    nrm: FloatArray,
    u: FloatArray,
    v: FloatArray,
    z: FloatArray,
    yaw: float,
    z0: float,
    rise: float,
    run: float,
    run_fit: float,
    u0: float,
    level_of: dict[int, float],
    risers: list[Riser],
    steps_seen: int,
    sensor_pose: FloatArray | None,
    cfg: PerceptionConfig,
    prior: StairMeasurement | None,
    sig: dict[str, float],
    bottom_slope: float | None = None,
) -> StairMeasurement | None:
    """Finish a :class:`StairMeasurement` from the fitted side profile (None: no step has points)."""
    c, s = math.cos(yaw), math.sin(yaw)
    x = u - u0
    raw: dict[int, tuple[float, float, float, float, float]] = {}
    for i in range(1, steps_seen + 1):
        h = z0 + i * rise
        on_tread = (
            (np.abs(z - h) < STEP_SURFACE_M)
            & (x > (i - 1) * run_fit + STEP_EDGE_INSET_M)
            & (x < i * run_fit - STEP_EDGE_INSET_M if i < steps_seen else x < i * run_fit + TOP_TREAD_REACH_M)
        )
        on_riser = (np.abs(x - (i - 1) * run_fit) < RISER_BAND_M) & (z > h - rise + STEP_SURFACE_M)
        on_riser &= z < h - STEP_SURFACE_M
        m = on_tread | on_riser
        if m.sum() < MIN_STEP_POINTS:
            continue
        xl, xh = (math.nan, math.nan)
        if on_tread.sum() >= MIN_TREAD_POINTS_FOR_DEPTH:
            xl, xh = float(x[on_tread].min()), float(x[on_tread].max())
        raw[i] = (h, *_extent(v[m]), xl, xh)
    if not raw:
        for r in risers:
            raw[r.index] = (z0 + r.index * rise, r.v_lo, r.v_hi, math.nan, math.nan)
    if not raw:
        log.debug("stairs: no tread or riser points on the %d fitted step(s)", steps_seen)
        return None
    top_step = None
    if steps_seen in raw:
        vr = (raw[steps_seen][1], raw[steps_seen][2])
        top_step = _top_step(pts, x, v, z, z0 + steps_seen * rise, vr, steps_seen, run_fit, sensor_pose, cfg)
    # a wall must rise above the higher of two neighbouring treads (the open side's stepped
    # profile is not a wall); walls run on past the seen steps (unseen steps, the landing)
    n_max = top_step if top_step is not None else steps_seen + WALL_STEPS_PAST_SEEN
    wall_base = z0 + np.clip(np.floor((x + WALL_BASE_LOOKAHEAD_M) / run_fit) + 1, 0, n_max) * rise
    nv = -nrm[:, 0] * s + nrm[:, 1] * c
    u_lo, u_hi = u0, u0 + steps_seen * run_fit + 1.0
    sides: dict[int, SideObservation] = {}
    edges: dict[int, dict[int, float]] = {+1: {}, -1: {}}
    for side in (+1, -1):
        seen_edges = {}
        for i, (h, lo, hi, _, _) in raw.items():
            ev = hi if side > 0 else lo
            xm = (i - 0.5) * run_fit
            p = np.array([(u0 + xm) * c - ev * s, (u0 + xm) * s + ev * c, h])
            if in_camera_view(p, sensor_pose, cfg.camera_hfov_deg, bottom_slope):
                seen_edges[i] = ev
        in_view = bool(seen_edges)
        ref = (
            float(np.median(list(seen_edges.values())))
            if in_view
            else (max(r[2] for r in raw.values()) if side > 0 else min(r[1] for r in raw.values()))
        )
        wall_v = _wall(side, ref, u, v, z, nv, wall_base, u_lo, u_hi, cfg)
        if wall_v is not None:
            in_view = True
            seen_edges = {i: wall_v for i in raw}
        if len(seen_edges) >= 2:
            # a straight staircase has one edge line: per-step outliers (an object at the edge,
            # occlusion, noise) are replaced by the consensus
            med = float(np.median(list(seen_edges.values())))
            seen_edges = {i: (e if abs(e - med) < cfg.edge_consensus_m else med) for i, e in seen_edges.items()}
        edges[side] = seen_edges
        sides[side] = SideObservation(
            in_view,
            (wall_v is not None) if in_view else None,
            float(np.median(list(seen_edges.values()))) if in_view else math.nan,
        )
    pw = prior.width_m if prior is not None and not math.isnan(prior.width_m) else math.nan
    v_pc = math.nan if prior is None else float(-prior.origin[0] * s + prior.origin[1] * c)  # its centre line
    if not math.isnan(pw):
        for side in (+1, -1):
            if sides[side].wall or not edges[side]:
                continue
            # a staircase does not narrow: an open edge measured inside the known one is a view
            # cut short (the field of view's side crosses the treads close up, an object on a tread
            # hides the tread behind it); fused, such frames took a 1.05 m staircase down to
            # 0.6 m and its centre line 23 cm sideways (development seeds, gen-100-0017)
            known = v_pc + side * pw / 2
            kept = {i: e for i, e in edges[side].items() if side * (known - e) <= EDGE_NARROWING_TOL_M}
            if len(kept) < len(edges[side]):
                log.debug("sides: side %+d edges %s inside the known %.3f: cut views", side, edges[side], known)
            edges[side] = kept
            if not kept:
                sides[side] = SideObservation(False, None, math.nan)
            else:
                sides[side] = SideObservation(True, False, float(np.median(list(kept.values()))))
    log.debug("sides: raw %s edges %s", {i: (round(r[1], 3), round(r[2], 3)) for i, r in raw.items()}, edges)
    both = [i for i in raw if i in edges[+1] and i in edges[-1]]
    if both:
        widths = [edges[+1][i] - edges[-1][i] for i in both]
        width = float(np.median(widths))
        vc = float(np.median([0.5 * (edges[+1][i] + edges[-1][i]) for i in both]))
        sig["width"] = max(float(np.std(widths)), MIN_WIDTH_SIGMA_M)
    else:
        width = math.nan
        if edges[+1] and not math.isnan(pw):
            vc = float(np.median(list(edges[+1].values()))) - pw / 2
        elif edges[-1] and not math.isnan(pw):
            vc = float(np.median(list(edges[-1].values()))) + pw / 2
        elif not math.isnan(pw):
            vc = v_pc  # neither edge measured: the known centre line
        else:
            vc = float(np.median([0.5 * (r[1] + r[2]) for r in raw.values()]))
        sig["width"] = SIGMA_DEFAULT["width"]
    steps: dict[int, tuple[float, float, float, float, float]] = {}
    for i, (h, lo, hi, xl, xh) in raw.items():
        # an edge outside the field of view is unknown (NaN), a walled one is the wall plane
        lo = edges[-1].get(i, math.nan)
        hi = edges[+1].get(i, math.nan)
        steps[i] = (h, lo - vc, hi - vc, xl, xh)
    origin = np.array([u0 * c - vc * s, u0 * s + vc * c, z0])
    sig.setdefault("rise", SIGMA_DEFAULT["rise"])
    sig.setdefault("run", SIGMA_DEFAULT["run"])
    sig.setdefault("yaw", SIGMA_DEFAULT["yaw"])
    sig["origin"] = SIGMA_ORIGIN_M[0] if not math.isnan(run) else SIGMA_ORIGIN_M[1]
    return StairMeasurement(
        origin=origin,
        yaw=yaw,
        rise_m=rise,
        run_m=run,
        width_m=width,
        ground_z=z0,
        steps=steps,
        left=SideObservation(sides[+1].in_view, sides[+1].wall, sides[+1].edge_y_m - vc),
        right=SideObservation(sides[-1].in_view, sides[-1].wall, sides[-1].edge_y_m - vc),
        steps_seen=steps_seen,
        n_risers=len(risers),
        n_treads=len(level_of),
        top_step=top_step,
        sigma=sig,
    )
