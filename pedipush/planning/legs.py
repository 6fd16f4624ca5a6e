"""Front-leg reach (analytic 3-DoF IK of Spot's leg), leg selection and push segmentation."""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pedipush.planning.settings import PlanningConfig
from pedipush.world import MovablePrimitive, PushDirection, Staircase
from pedipush.world.geometry import FloatArray, OrientedBox, box_iou

# Spot leg geometry (shared/REFERENCE.md): body frame x forward, y left, z up.
HIP_X, HIP_Y = 0.29785, 0.055
HIP_TO_HY_Y = 0.1109
THIGH = np.array([0.025, -0.3205])  # hy → knee in the thigh's (x, z) plane
SHANK = 0.3365  # knee → foot centre, straight down the shank
LIMITS = np.array([[-0.785, 0.785], [-0.899, 2.295], [-2.793, -0.255]])
STANDING = np.array([0.0, 1.04, -1.8])
FRONT_LEGS = ("fl", "fr")
_L1 = float(np.hypot(*THIGH))
_ALPHA = math.atan2(THIGH[0], -THIGH[1])


class PlanningError(Exception):
    """A foot path could not be planned; ``str()`` says why."""


class UnreachableError(PlanningError):
    """A foot path leaves the selected leg's reachable workspace; ``reason`` says where."""

    def __init__(self, reason: str) -> None:
        self.reason = reason
        super().__init__(reason)


def side(leg: str) -> float:
    if leg not in FRONT_LEGS:
        raise ValueError(f"pushing leg must be one of {FRONT_LEGS}, got {leg!r}")
    return 1.0 if leg == "fl" else -1.0


def hip_origin(leg: str) -> FloatArray:
    return np.array([HIP_X, side(leg) * HIP_Y, 0.0])


@dataclass(frozen=True)
class BodyPose:
    """Planar body pose in odom (x, y, yaw) plus the body's height ``z`` (pitch/roll ignored)."""

    x: float
    y: float
    yaw: float
    z: float

    def matrix(self) -> FloatArray:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.array([[c, -s, 0, self.x], [s, c, 0, self.y], [0, 0, 1, self.z], [0, 0, 0, 1.0]])

    def to_body(self, points: npt.ArrayLike) -> FloatArray:
        p = np.atleast_2d(np.asarray(points, dtype=np.float64)) - [self.x, self.y, self.z]
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.column_stack([c * p[:, 0] + s * p[:, 1], -s * p[:, 0] + c * p[:, 1], p[:, 2]])

    def to_odom(self, points: npt.ArrayLike) -> FloatArray:
        p = np.atleast_2d(np.asarray(points, dtype=np.float64))
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.column_stack([c * p[:, 0] - s * p[:, 1] + self.x, s * p[:, 0] + c * p[:, 1] + self.y,
                                p[:, 2] + self.z])

    def shifted(self, delta_xy: npt.ArrayLike) -> BodyPose:
        d = np.asarray(delta_xy, dtype=np.float64)
        return BodyPose(self.x + float(d[0]), self.y + float(d[1]), self.yaw, self.z)


# ---------------------------------------------------------------------------- kinematics
def leg_fk(leg: str, q: npt.ArrayLike) -> FloatArray:
    """Foot centres (N, 3) in the body frame for joint angles (N, 3) = (hx, hy, kn)."""
    q = np.atleast_2d(np.asarray(q, dtype=np.float64))
    hx, hy, kn = q[:, 0], q[:, 1], q[:, 2]
    # sagittal chain: R_y(hy) · (THIGH + R_y(kn) · (0, -SHANK)); R_y maps (x, z) → (cx + sz, -sx + cz)
    vx = THIGH[0] - SHANK * np.sin(kn)
    vz = THIGH[1] - SHANK * np.cos(kn)
    fx = np.cos(hy) * vx + np.sin(hy) * vz
    fz = -np.sin(hy) * vx + np.cos(hy) * vz
    lat = side(leg) * HIP_TO_HY_Y
    y = np.cos(hx) * lat - np.sin(hx) * fz
    z = np.sin(hx) * lat + np.cos(hx) * fz
    return np.column_stack([fx, y, z]) + hip_origin(leg)


def leg_ik(leg: str, feet_body: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Analytic IK (foot below the hip, knee backwards like Spot's).

    Returns joint angles (N, 3) and a reach margin (N,) in rad: the smallest distance to a joint
    limit, negative when a limit is violated or the point is out of the leg's length.
    """
    d = np.atleast_2d(np.asarray(feet_body, dtype=np.float64)) - hip_origin(leg)
    lat = side(leg) * HIP_TO_HY_Y
    rho2 = d[:, 1] ** 2 + d[:, 2] ** 2
    short = np.sqrt(np.maximum(lat**2 - rho2, 0.0))  # too close to the hx axis
    fz = -np.sqrt(np.maximum(rho2 - lat**2, 0.0))
    hx = np.arctan2(d[:, 2], d[:, 1]) - np.arctan2(fz, lat)
    hx = (hx + np.pi) % (2 * np.pi) - np.pi
    fx = d[:, 0]
    dist2 = fx**2 + fz**2
    cos_k = (dist2 - _L1**2 - SHANK**2) / (2 * _L1 * SHANK)
    excess = np.maximum(np.abs(cos_k) - 1.0, 0.0)
    kn = -np.arccos(np.clip(cos_k, -1.0, 1.0)) - _ALPHA
    vx = THIGH[0] - SHANK * np.sin(kn)
    vz = THIGH[1] - SHANK * np.cos(kn)
    hy = np.arctan2(vz, vx) - np.arctan2(fz, fx)
    hy = (hy + np.pi) % (2 * np.pi) - np.pi
    q = np.column_stack([hx, hy, kn])
    margin = np.minimum(q - LIMITS[:, 0], LIMITS[:, 1] - q).min(axis=1)
    margin = np.where((excess > 0) | (short > 0), -1.0 - excess - short, margin)
    return q, margin


def reach_margin(leg: str, body: BodyPose, points_odom: npt.ArrayLike, cfg: PlanningConfig) -> FloatArray:
    """Reach margin (N,) of odom foot centres from ``body``; the inward limit counts as a limit."""
    pb = body.to_body(points_odom)
    _, m = leg_ik(leg, pb)
    inward = cfg.max_inward_m + side(leg) * pb[:, 1]  # > 0 while on the leg's own side (+ allowance)
    return np.where(inward < 0, np.minimum(m, inward), m)


class ReachTable:
    """Precomputed reachable set of one front leg in the body frame (a boolean voxel table).

    A cell is reachable when the exact IK margin at its centre is at least the configured
    minimum plus ``extra_rad``. Lookups round to the nearest cell, so the table is approximate
    near the boundary: planners search with it and verify paths with the exact IK.
    """

    def __init__(self, leg: str, cfg: PlanningConfig, cell_m: float = 0.01, extra_rad: float = 0.0) -> None:
        self.leg, self.cell_m = leg, float(cell_m)
        # the leg's whole reach (hip ± 0.69 m) on its own side, plus the inward allowance
        y_in, y_out = -cfg.max_inward_m - 0.01, 0.80
        y_lo, y_hi = (y_in, y_out) if leg == "fl" else (-y_out, -y_in)
        self.LO = np.array([-0.45, y_lo, -0.72])
        self.HI = np.array([1.0, y_hi, 0.30])
        n = np.ceil((self.HI - self.LO) / cell_m).astype(int) + 1
        axes = [self.LO[a] + np.arange(n[a]) * cell_m for a in range(3)]
        g = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        _, m = leg_ik(leg, g)
        inward = cfg.max_inward_m + side(leg) * g[:, 1]
        m = np.minimum(m, np.where(inward < 0, inward, np.inf))
        self.table = (m >= cfg.min_reach_margin_rad + extra_rad).reshape(tuple(n))

    def ok(self, body: BodyPose, points_odom: npt.ArrayLike) -> npt.NDArray[np.bool_]:
        i = np.rint((body.to_body(points_odom) - self.LO) / self.cell_m).astype(np.int64)
        inside = ((i >= 0) & (i < np.array(self.table.shape))).all(axis=1)
        out = np.zeros(len(i), dtype=bool)
        j = i[inside]
        out[inside] = self.table[j[:, 0], j[:, 1], j[:, 2]]
        return out


def reach_margin_point(leg: str, body: BodyPose, p: tuple[float, float, float], cfg: PlanningConfig) -> float:
    """Scalar twin of :func:`reach_margin` for one odom point (pure Python, for sampling planners)."""
    c, s = math.cos(body.yaw), math.sin(body.yaw)
    dx, dy, dz = p[0] - body.x, p[1] - body.y, p[2] - body.z
    sd = side(leg)
    bx, by = c * dx + s * dy, -s * dx + c * dy
    x, y, z = bx - HIP_X, by - sd * HIP_Y, dz
    lat = sd * HIP_TO_HY_Y
    rho2 = y * y + z * z
    if rho2 <= lat * lat:
        return -1.0
    fz = -math.sqrt(rho2 - lat * lat)
    hx = (math.atan2(z, y) - math.atan2(fz, lat) + math.pi) % (2 * math.pi) - math.pi
    cos_k = (x * x + fz * fz - _L1**2 - SHANK**2) / (2 * _L1 * SHANK)
    if abs(cos_k) > 1.0:
        return -1.0 - (abs(cos_k) - 1.0)
    kn = -math.acos(cos_k) - _ALPHA
    vx, vz = THIGH[0] - SHANK * math.sin(kn), THIGH[1] - SHANK * math.cos(kn)
    hy = (math.atan2(vz, vx) - math.atan2(fz, x) + math.pi) % (2 * math.pi) - math.pi
    m = min(hx - LIMITS[0, 0], LIMITS[0, 1] - hx, hy - LIMITS[1, 0], LIMITS[1, 1] - hy,
            kn - LIMITS[2, 0], LIMITS[2, 1] - kn)
    inward = cfg.max_inward_m + sd * by
    return float(min(m, inward) if inward < 0 else m)


_TABLES: dict[tuple[str, float, float, float], ReachTable] = {}


def reach_table(leg: str, cfg: PlanningConfig) -> ReachTable:
    """The process-wide cached ReachTable for a leg and the config's reach limits (~1 s to build)."""
    key = (leg, cfg.min_reach_margin_rad, cfg.max_inward_m, 0.01)
    if key not in _TABLES:
        _TABLES[key] = ReachTable(leg, cfg)
    return _TABLES[key]


def check_reach(leg: str, body: BodyPose, points_odom: FloatArray, cfg: PlanningConfig,
                what: str) -> float:
    """Minimum reach margin of a path, or UnreachableError naming the first bad point."""
    m = reach_margin(leg, body, points_odom, cfg)
    bad = np.flatnonzero(m < cfg.min_reach_margin_rad)
    if bad.size:
        k = int(bad[0])
        p = body.to_body(points_odom[k])[0]
        q, _ = leg_ik(leg, p)
        raise UnreachableError(
            f"{what}: point {k}/{len(m)} at body-frame {np.round(p, 3).tolist()} m is outside the {leg} "
            f"leg's workspace (reach margin {m[k]:+.3f} rad < {cfg.min_reach_margin_rad:.3f}; "
            f"IK hx/hy/kn {np.round(q[0], 3).tolist()} rad, limits {LIMITS.tolist()})")
    return float(m.min())


def standing_height(cfg: PlanningConfig) -> float:
    """Body height over the support at which the standing-pose foot sphere just touches it."""
    return cfg.foot_radius_m - float(leg_fk("fl", STANDING)[0, 2])


def rest_foot(leg: str, body: BodyPose) -> FloatArray:
    """The foot centre (odom) in Spot's standing pose at ``body``."""
    return np.asarray(body.to_odom(leg_fk(leg, STANDING))[0])


# ---------------------------------------------------------------------------- push geometry
def push_height_z(primitive: MovablePrimitive, cfg: PlanningConfig) -> float:
    """Foot-centre height of the push: push_height above the object's bottom, below its top."""
    box = primitive.path[0]
    return min(box.bottom_z + cfg.push_height_m, box.bottom_z + 0.6 * float(box.size[2]))


def _unit(primitive: MovablePrimitive) -> FloatArray:
    return np.asarray(primitive.direction_vec / np.linalg.norm(primitive.direction_vec))


def push_points(primitive: MovablePrimitive, d: npt.ArrayLike, cfg: PlanningConfig) -> FloatArray:
    """Foot centres (N, 3) at push distances ``d``: the contact point backed off by the radius."""
    d = np.atleast_1d(np.asarray(d, dtype=np.float64))
    u = primitive.direction_vec / np.linalg.norm(primitive.direction_vec)
    p = primitive.start + d[:, None] * u - cfg.foot_radius_m * u
    p[:, 2] = push_height_z(primitive, cfg)
    return np.asarray(p)


@dataclass(frozen=True)
class PushSegment:
    """The part [d0, d1] of a primitive one stance reaches, and the stance for the next part."""

    leg: str
    body: BodyPose
    d0_m: float
    d1_m: float
    margin_rad: float
    next_body: BodyPose | None  # None when d1 reaches the primitive's end

    @property
    def length_m(self) -> float:
        return self.d1_m - self.d0_m


def reachable_segment(primitive: MovablePrimitive, leg: str, body: BodyPose, cfg: PlanningConfig,
                      d0_m: float = 0.0, step_m: float = 0.005, d_max_m: float | None = None) -> PushSegment:
    """Longest push from ``d0_m`` the leg reaches from ``body`` (≤ max_push_segment_m, ≤ ``d_max_m``).

    The next stance is ``body`` translated along the push by the segment length, so the next
    segment starts where this one started relative to the body (re-alignment between pushes).
    """
    total = primitive.length_m if d_max_m is None else min(primitive.length_m, d_max_m)
    if d0_m >= total - 1e-9:
        raise ValueError(f"segment start {d0_m:.3f} m is at or past the primitive's end ({total:.3f} m)")
    end = min(total, d0_m + cfg.max_push_segment_m)
    d = np.append(np.arange(d0_m, end, step_m), end)
    pts = push_points(primitive, d, cfg)
    check_reach(leg, body, pts[:1] - cfg.standoff_m * _unit(primitive), cfg, "pre-contact point")
    check_reach(leg, body, pts[:1], cfg, "push start")
    # a segment may end at d when the push point and the retreat point behind it are reachable
    m = np.minimum(reach_margin(leg, body, pts, cfg),
                   reach_margin(leg, body, pts - cfg.standoff_m * _unit(primitive), cfg))
    ok = m >= cfg.min_reach_margin_rad
    n_ok = int(np.argmin(ok)) if not ok.all() else len(d)
    d1 = float(d[n_ok - 1])
    if d1 - d0_m < 2 * step_m:
        raise UnreachableError(f"push from {d0_m:.3f} m: the {leg} leg reaches only {d1 - d0_m:.3f} m of it "
                               f"from this stance (margin falls below {cfg.min_reach_margin_rad} rad)")
    nxt = None
    if d1 < total - 1e-6:
        nxt = body.shifted((primitive.direction_vec * (d1 - d0_m))[:2])
    return PushSegment(leg, body, d0_m, d1, float(m[:n_ok].min()), nxt)


def terrain_z(stairs: Staircase | None, xy: npt.ArrayLike, ground_z: float = 0.0) -> float:
    """Support height under an odom point: a tread when on the staircase, else the ground."""
    if stairs is None:
        return ground_z
    ground_z = float(stairs.origin[2])
    p = stairs.to_stair([[*np.asarray(xy, dtype=np.float64)[:2], 0.0]])[0]
    i = stairs.tread_index_at(float(p[0]))
    y_lo, y_hi = stairs.lateral_extent(max(i, 1))
    if i == 0 or not (y_lo <= p[1] <= y_hi):
        return ground_z
    return stairs.tread_height(i)


def stance_for(primitive: MovablePrimitive, leg: str, stairs: Staircase | None, cfg: PlanningConfig,
               d0_m: float = 0.0, foothold_free: Callable[[FloatArray], bool] | None = None,
               d_max_m: float | None = None,
               body_free: Callable[[BodyPose], bool] | None = None) -> PushSegment:
    """Body pose facing up the stairs that gives ``leg`` the longest, then widest-margin push.

    Searches the body's lateral offset (and ±6 cm along the stairs); the body stands about
    ``foot_ahead_m`` behind the contact point at standing height above the front feet's support
    (pitch on stairs is ignored; the executor plans from the measured pose).
    ``foothold_free(foot_centre)`` rejects stances whose front feet would stand in or under an
    object.
    """
    left = primitive.direction_vec * (1.0 if primitive.direction is PushDirection.LEFT else -1.0)
    yaw = stairs.yaw if stairs is not None else math.atan2(left[1], left[0]) - math.pi / 2
    fwd = np.array([math.cos(yaw), math.sin(yaw)])
    lat = np.array([-fwd[1], fwd[0]])
    d_end = min(primitive.length_m if d_max_m is None else d_max_m, d0_m + cfg.max_push_segment_m)
    mid = push_points(primitive, [(d0_m + d_end) / 2], cfg)[0, :2]
    h = standing_height(cfg)
    bodies: list[BodyPose] = []
    for ahead, off in itertools.product((0.0, -0.06, 0.06), np.arange(-0.45, 0.451, 0.015)):
        xy = mid - (cfg.foot_ahead_m + ahead) * fwd + off * lat
        flat = BodyPose(float(xy[0]), float(xy[1]), yaw, 0.0)
        z = max(terrain_z(stairs, rest_foot(f, flat), primitive.path[0].bottom_z) for f in FRONT_LEGS)
        bodies.append(BodyPose(flat.x, flat.y, yaw, z + h))
    # one batched IK rejects the stances that cannot reach the pre-contact point, the push start
    # or the lifted rest foot, before the per-stance checks
    p0 = push_points(primitive, [d0_m], cfg)[0]
    key_pts = np.array([p0, p0 - cfg.standoff_m * _unit(primitive)])
    lift_body = leg_fk(leg, STANDING)[0] + np.array([0.0, 0.0, cfg.lift_m])
    c, sn = math.cos(yaw), math.sin(yaw)
    origins = np.array([[b.x, b.y, b.z] for b in bodies])
    rel = key_pts[None, :, :] - origins[:, None, :]
    local = np.stack([c * rel[..., 0] + sn * rel[..., 1], -sn * rel[..., 0] + c * rel[..., 1], rel[..., 2]],
                     axis=-1)
    local = np.concatenate([local, np.broadcast_to(lift_body, (len(bodies), 1, 3))], axis=1)
    _, m = leg_ik(leg, local.reshape(-1, 3))
    inward = cfg.max_inward_m + side(leg) * local.reshape(-1, 3)[:, 1]
    m = np.where(inward < 0, np.minimum(m, inward), m).reshape(len(bodies), 3)
    feasible = (m >= cfg.min_reach_margin_rad).all(axis=1)
    best: tuple[tuple[float, float], PushSegment] | None = None
    reasons: list[str] = []
    if not feasible.any():
        k = int(np.argmax(m.min(axis=1)))
        what = ("push start", "pre-contact point", "lifted rest foot")[int(np.argmin(m[k]))]
        raise UnreachableError(f"no body pose gives the {leg} leg this push: the {what} stays out of "
                               f"reach (best margin {m[k].min():+.3f} rad < {cfg.min_reach_margin_rad})")
    for body in (bodies[int(k)] for k in np.flatnonzero(feasible)):
        if foothold_free is not None and not all(foothold_free(rest_foot(f, body)) for f in FRONT_LEGS):
            continue
        if body_free is not None and not body_free(body):
            reasons.append("the body would touch an object")
            continue
        try:
            seg = reachable_segment(primitive, leg, body, cfg, d0_m, d_max_m=d_max_m)
        except UnreachableError as e:
            reasons.append(e.reason)
            continue
        key = (round(seg.length_m, 2), seg.margin_rad)
        if best is None or key > best[0]:
            best = (key, seg)
    if best is None:
        why = reasons[len(reasons) // 2] if reasons else "every stance's footholds are blocked"
        raise UnreachableError(f"no body pose gives the {leg} leg this push ({why})")
    return best[1]


#: Spot's body box (length, width, height) and the clearance kept from objects when standing
BODY_SIZE_M = (0.84, 0.24, 0.18)
BODY_CLEARANCE_M = 0.04


def body_clear_of(boxes: Sequence[OrientedBox]) -> Callable[[BodyPose], bool]:
    """Test for a stance: the body box (grown by BODY_CLEARANCE_M) intersects none of ``boxes``."""
    size = np.array(BODY_SIZE_M) + 2 * BODY_CLEARANCE_M

    def free(body: BodyPose) -> bool:
        mine = OrientedBox(np.array([body.x, body.y, body.z]), size, body.yaw)
        return all(box_iou(mine, b) == 0.0 for b in boxes)

    return free


def preferred_leg(direction: PushDirection) -> str:
    """Pushing left is a right-leg sweep toward the centre, and vice versa."""
    return "fr" if direction is PushDirection.LEFT else "fl"


def _score(seg: PushSegment, primitive: MovablePrimitive, cfg: PlanningConfig) -> tuple[float, float]:
    bonus = cfg.leg_preference_rad if seg.leg == preferred_leg(primitive.direction) else 0.0
    return round(seg.length_m, 2), seg.margin_rad + bonus


def select_leg(primitive: MovablePrimitive, body: BodyPose, cfg: PlanningConfig,
               d0_m: float = 0.0, d_max_m: float | None = None) -> PushSegment:
    """The front leg covering the most of the push from this stance, then the largest margin."""
    segs: list[PushSegment] = []
    reasons: list[str] = []
    for leg in FRONT_LEGS:
        try:
            segs.append(reachable_segment(primitive, leg, body, cfg, d0_m, d_max_m=d_max_m))
        except UnreachableError as e:
            reasons.append(f"{leg}: {e.reason}")
    if not segs:
        raise UnreachableError("no front leg reaches the push from this stance — " + "; ".join(reasons))
    return max(segs, key=lambda s: _score(s, primitive, cfg))


def choose_stance(primitive: MovablePrimitive, stairs: Staircase | None, cfg: PlanningConfig,
                  d0_m: float = 0.0, foothold_free: Callable[[FloatArray], bool] | None = None,
                  d_max_m: float | None = None,
                  body_free: Callable[[BodyPose], bool] | None = None) -> PushSegment:
    """Leg and body pose (alignment target) for the push from ``d0_m``: best of both front legs."""
    segs: list[PushSegment] = []
    reasons: list[str] = []
    for leg in FRONT_LEGS:
        try:
            segs.append(stance_for(primitive, leg, stairs, cfg, d0_m, foothold_free, d_max_m, body_free))
        except UnreachableError as e:
            reasons.append(f"{leg}: {e.reason}")
    if not segs:
        raise UnreachableError("no stance reaches the push — " + "; ".join(reasons))
    return max(segs, key=lambda s: _score(s, primitive, cfg))
