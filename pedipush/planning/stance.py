"""Push geometry, stance search and leg selection: where the body stands for a push, which leg."""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pedipush.planning.legs import (
    FOOT_RADIUS_M,
    FRONT_LEGS,
    HIP_X,
    SHANK_RADIUS_M,
    STANDING,
    BodyPose,
    UnreachableError,
    check_reach,
    leg_fk,
    leg_ik,
    reach_margin,
    rest_foot,
    shank_points,
    side,
    standing_height,
)
from pedipush.planning.settings import PlanningConfig
from pedipush.world import MovablePrimitive, PushDirection, Staircase
from pedipush.world.geometry import FloatArray, OrientedBox, box_iou

#: Spot pitches its body with the stairs; the stance prediction caps it like the walker does
STANCE_MAX_PITCH_RAD = 0.6
#: half the robot's lateral extent in the standing pose (outer faces of the legs and feet)
ROBOT_HALF_WIDTH_M = 0.21
#: lateral room kept between the legs and a wall (the tripod shifts and yaws the body a little)
WALL_CLEARANCE_M = 0.04
#: stance candidates: the body this much behind or ahead of the nominal ``foot_ahead_m`` (m),
#: shifted laterally along the step within ±STANCE_LATERAL_RANGE_M in STANCE_LATERAL_STEP_M steps
STANCE_AHEAD_OFFSETS_M = (0.0, -0.06, 0.06)
STANCE_LATERAL_RANGE_M = 0.45
STANCE_LATERAL_STEP_M = 0.015
#: the terrain profile runs on this far before the first riser and past the last tread (m)
PROFILE_PAD_M = 10.0
#: a foot's support is flat when the terrain either side of it is within this of its height (m)
FLAT_SUPPORT_M = 0.005


# ---------------------------------------------------------------------------- push geometry
def push_height_z(primitive: MovablePrimitive, cfg: PlanningConfig) -> float:
    """Foot-centre height of the push: push_height above the object's bottom, at most
    ``push_height_cap_share`` of its height and ``top_push_below_m`` below its top."""
    box = primitive.path[0]
    h = float(box.size[2])
    return min(
        box.bottom_z + cfg.push_height_m,
        box.bottom_z + cfg.push_height_cap_share * h,
        box.bottom_z + h - cfg.top_push_below_m,
    )


def _unit(primitive: MovablePrimitive) -> FloatArray:
    return np.asarray(primitive.direction_vec / np.linalg.norm(primitive.direction_vec))


def push_points(primitive: MovablePrimitive, d: npt.ArrayLike, cfg: PlanningConfig) -> FloatArray:
    """Foot centres (N, 3) at push distances ``d``: the contact point backed off by the radius."""
    d = np.atleast_1d(np.asarray(d, dtype=np.float64))
    u = primitive.direction_vec / np.linalg.norm(primitive.direction_vec)
    p = primitive.start + d[:, None] * u - FOOT_RADIUS_M * u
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


def shank_clearance(stairs: Staircase | None, points_odom: npt.ArrayLike) -> FloatArray:
    """Signed distance (...,) of odom points to the staircase's side profile (treads, risers, the
    tread noses), negative inside the steps; points beside the treads see only the ground plane."""
    pts = np.asarray(points_odom, dtype=np.float64)
    flat = pts.reshape(-1, 3)
    if stairs is None:
        return np.asarray(flat[:, 2]).reshape(pts.shape[:-1])
    p = stairs.to_stair(flat)
    n = stairs.total_steps or max(stairs.steps_seen, 1)
    run, rise = stairs.run_m, stairs.rise_m
    # profile polyline in (x, z): ground, then riser k and tread k for k = 1..n, then the landing
    xs = [-PROFILE_PAD_M, 0.0]
    zs = [0.0, 0.0]
    for k in range(1, n + 1):
        xs += [(k - 1) * run, k * run]
        zs += [k * rise, k * rise]
    xs[-1] += PROFILE_PAD_M
    a = np.column_stack([xs[:-1], zs[:-1]])
    b = np.column_stack([xs[1:], zs[1:]])
    q = p[:, [0, 2]]
    ab = b - a
    t = np.clip(np.einsum("nsk,sk->ns", q[:, None, :] - a[None], ab) / np.einsum("sk,sk->s", ab, ab), 0.0, 1.0)
    d = np.linalg.norm(q[:, None, :] - (a[None] + t[..., None] * ab[None]), axis=2).min(axis=1)
    idx = np.clip(np.floor(p[:, 0] / run).astype(int) + 1, 0, n)
    support = np.where(p[:, 0] < 0, 0.0, idx * rise)
    d = np.where(p[:, 2] < support, -d, d)
    half = stairs.width_m / 2
    beside = np.abs(p[:, 1] - stairs.y_center_m) > half
    return np.asarray(np.where(beside, p[:, 2], d)).reshape(pts.shape[:-1])


def shank_margin(
    leg: str, body: BodyPose, feet_odom: npt.ArrayLike, stairs: Staircase | None, cfg: PlanningConfig
) -> FloatArray:
    """Clearance (N,) of the lower leg to the steps for foot centres ``feet_odom``, less the
    capsule radius, plus the allowed graze ``shin_graze_m``: negative when the shin would press
    on a tread nose."""
    if stairs is None:
        return np.full(len(np.atleast_2d(feet_odom)), np.inf)
    c = shank_clearance(stairs, shank_points(leg, body, feet_odom))
    return np.asarray(c.min(axis=1) - SHANK_RADIUS_M + cfg.shin_graze_m)


def reachable_segment(
    primitive: MovablePrimitive,
    leg: str,
    body: BodyPose,
    cfg: PlanningConfig,
    d0_m: float = 0.0,
    step_m: float = 0.005,
    d_max_m: float | None = None,
    stairs: Staircase | None = None,
) -> PushSegment:
    """Longest push from ``d0_m`` the leg reaches from ``body`` (≤ max_push_segment_m, ≤ ``d_max_m``).

    With ``stairs`` and ``cfg.stance_on_terrain`` the lower leg must also stay clear of the steps
    along the push (on steep stairs the shin of a foot pushing on the next tread comes down onto
    that tread's nose).
    The next stance is ``body`` translated along the push by the segment length, so the next
    segment starts where this one started relative to the body (re-alignment between pushes).
    """
    total = primitive.length_m if d_max_m is None else min(primitive.length_m, d_max_m)
    if d0_m >= total - 1e-9:
        raise ValueError(f"segment start {d0_m:.3f} m is at or past the primitive's end ({total:.3f} m)")
    end = min(total, d0_m + cfg.max_push_segment_m)
    d = np.append(np.arange(d0_m, end, step_m), end)
    pts = push_points(primitive, d, cfg)
    back = pts - cfg.standoff_m * _unit(primitive)
    check_reach(leg, body, back[:1], cfg, "pre-contact point")
    check_reach(leg, body, pts[:1], cfg, "push start")
    # a segment may end at d when the push point and the retreat point behind it are reachable
    m = np.minimum(reach_margin(leg, body, pts, cfg), reach_margin(leg, body, back, cfg))
    ok = m >= cfg.min_reach_margin_rad
    if stairs is not None and cfg.stance_on_terrain:
        shin = np.minimum(shank_margin(leg, body, pts, stairs, cfg), shank_margin(leg, body, back, stairs, cfg))
        if shin[0] < 0:
            raise UnreachableError(
                f"push from {d0_m:.3f} m: the {leg} shin would press "
                f"{cfg.shin_graze_m - shin[0]:.3f} m into a tread nose"
            )
        ok &= shin >= 0
    n_ok = int(np.argmin(ok)) if not ok.all() else len(d)
    d1 = float(d[n_ok - 1])
    if d1 - d0_m < 2 * step_m:
        raise UnreachableError(
            f"push from {d0_m:.3f} m: the {leg} leg reaches only {d1 - d0_m:.3f} m of it "
            f"from this stance (reach margin or shin clearance runs out)"
        )
    nxt = None
    if d1 < total - 1e-6:
        nxt = body.shifted((primitive.direction_vec * (d1 - d0_m))[:2])
    return PushSegment(leg, body, d0_m, d1, float(m[:n_ok].min()), nxt)


def terrain_zs(stairs: Staircase | None, xy: npt.ArrayLike, ground_z: float = 0.0) -> FloatArray:
    """Support heights (...,) under odom points (..., ≥2): a tread when on the staircase, else the ground."""
    pts = np.asarray(xy, dtype=np.float64)
    flat = pts.reshape(-1, pts.shape[-1])[:, :2]
    if stairs is None:
        return np.full(pts.shape[:-1], float(ground_z))
    ground = float(stairs.origin[2])
    p = stairs.to_stair(np.column_stack([flat, np.zeros(len(flat))]))
    i = np.where(p[:, 0] < 0, 0, np.floor(p[:, 0] / stairs.run_m).astype(int) + 1)
    if stairs.total_steps is not None:
        i = np.minimum(i, stairs.total_steps)
    z = np.full(len(flat), ground)
    for k in np.unique(i[i > 0]):
        y_lo, y_hi = stairs.lateral_extent(int(k))
        on = (i == k) & (p[:, 1] >= y_lo) & (p[:, 1] <= y_hi)
        z[on] = stairs.tread_height(int(k))
    return z.reshape(pts.shape[:-1])


def terrain_z(stairs: Staircase | None, xy: npt.ArrayLike, ground_z: float = 0.0) -> float:
    """Support height under an odom point: a tread when on the staircase, else the ground."""
    return float(terrain_zs(stairs, np.asarray(xy, dtype=np.float64)[None, :2], ground_z)[0])


#: Spot keeps its feet off tread edges: a foot moves along the walk by one of these shifts until
#: the support is flat EDGE_MARGIN_M either side (the sim's walker does the same)
FOOT_SHIFTS_M = (0.0, 0.03, -0.03, 0.06, -0.06, 0.09, -0.09, 0.12, -0.12)
EDGE_MARGIN_M = 0.06


def footholds(stairs: Staircase | None, xy: npt.ArrayLike, yaw: float, ground_z: float = 0.0) -> FloatArray:
    """(N, 3) (x, y, support z) where standing feet nominally at ``xy`` (N, ≥2) land: each moves
    along the walk by the first of FOOT_SHIFTS_M whose support is flat EDGE_MARGIN_M either side
    (off the tread edges), else stays where it is."""
    p = np.atleast_2d(np.asarray(xy, dtype=np.float64))[:, :2]
    u = np.array([math.cos(yaw), math.sin(yaw)])
    shifts = np.asarray(FOOT_SHIFTS_M)
    probes = np.array([0.0, -EDGE_MARGIN_M, EDGE_MARGIN_M])
    q = p[:, None, None, :] + (shifts[None, :, None, None] + probes[None, None, :, None]) * u  # (N, S, 3, 2)
    h = terrain_zs(stairs, q, ground_z)  # (N, S, 3)
    flat = np.asarray((np.abs(h[..., 1:] - h[..., :1]) < FLAT_SUPPORT_M).all(axis=2))  # (N, S)
    k = np.argmax(flat, axis=1)
    found = flat[np.arange(len(p)), k]
    out = np.column_stack([q[np.arange(len(p)), k, 0], h[np.arange(len(p)), k, 0]])
    out[~found] = np.column_stack([p[~found], h[~found, 0, 0]])  # shift 0 is the foot's own spot
    return out


def foothold(stairs: Staircase | None, xy: npt.ArrayLike, yaw: float, ground_z: float = 0.0) -> FloatArray:
    """(x, y, support z) where a standing foot nominally at ``xy`` lands, off the tread edges."""
    return footholds(stairs, np.asarray(xy, dtype=np.float64)[None, :2], yaw, ground_z)[0]


def _feet_flat(xy: FloatArray, yaw: float) -> FloatArray:
    """(B, 4, 2) nominal standing feet (fl, fr, hl, hr) of bodies at (x, y) (B, 2) heading ``yaw``,
    laid out flat (the front legs' standing pose, mirrored and moved back to the hind hips)."""
    c, s_ = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, -s_], [s_, c]])
    nominal = leg_fk("fl", STANDING)[0]
    feet_b = np.array([nominal * [1.0, s, 1.0] - [dx, 0.0, 0.0] for dx in (0.0, 2 * HIP_X) for s in (1.0, -1.0)])
    return np.asarray(xy[:, None, :] + (feet_b[:, :2] @ rot.T)[None])


def standing_feet(body: BodyPose, stairs: Staircase | None) -> FloatArray:
    """(4, 3) foot centres where the walker puts all four feet standing at ``body``: on their
    :func:`footholds`, off the tread edges (what Spot and the sim's walker do on stairs)."""
    f = footholds(stairs, _feet_flat(np.array([[body.x, body.y]]), body.yaw)[0], body.yaw)
    return np.column_stack([f[:, :2], f[:, 2] + FOOT_RADIUS_M])


def _on_terrain(stairs: Staircase | None, xy: FloatArray, yaw: float, ground_z: float) -> tuple[FloatArray, FloatArray]:
    """(height, pitch) (B,) of bodies standing at (x, y) (B, 2) with every foot on its foothold:
    standing height over the mean foot height, pitched with the terrain between the front and
    the hind feet (how Spot, and the sim's walker, stand on stairs)."""
    z = footholds(stairs, _feet_flat(xy, yaw).reshape(-1, 2), yaw, ground_z)[:, 2].reshape(-1, 4)
    front, hind = z[:, :2].mean(axis=1), z[:, 2:].mean(axis=1)
    pitch = np.clip(-np.arctan2(front - hind, 2 * HIP_X), -STANCE_MAX_PITCH_RAD, STANCE_MAX_PITCH_RAD)
    return z.mean(axis=1) + standing_height(), pitch


def stance_poses(
    stairs: Staircase | None, xy: npt.ArrayLike, yaw: float, ground_z: float, cfg: PlanningConfig
) -> list[BodyPose]:
    """The standing body poses at (x, y) (B, 2), all heading ``yaw``. With ``cfg.stance_on_terrain``
    each foot is on its :func:`foothold`, the body at standing height over the mean foot height and
    pitched with the terrain between the front and the hind feet (how Spot, and the sim's walker,
    stand on stairs); otherwise the body is level at standing height over the front feet's support."""
    xy = np.atleast_2d(np.asarray(xy, dtype=np.float64))[:, :2]
    if not cfg.stance_on_terrain:
        z = terrain_zs(stairs, _feet_flat(xy, yaw)[:, :2], ground_z).max(axis=1)  # the front feet's support
        return [
            BodyPose(float(x), float(y), yaw, float(h) + standing_height()) for (x, y), h in zip(xy, z, strict=True)
        ]
    height, pitch = _on_terrain(stairs, xy, yaw, ground_z)
    return [
        BodyPose(float(x), float(y), yaw, float(h), float(p)) for (x, y), h, p in zip(xy, height, pitch, strict=True)
    ]


def stance_pose(
    stairs: Staircase | None, x: float, y: float, yaw: float, ground_z: float, cfg: PlanningConfig
) -> BodyPose:
    """The standing body pose at (x, y, yaw) (:func:`stance_poses`)."""
    return stance_poses(stairs, [[x, y]], yaw, ground_z, cfg)[0]


def stance_rest_feet(
    leg: str, bodies: Sequence[BodyPose], stairs: Staircase | None, cfg: PlanningConfig, ground_z: float = 0.0
) -> FloatArray:
    """Centres (B, 3, odom) of ``leg``'s foot standing at each body: on its foothold, off the tread
    edges (with ``cfg.stance_on_terrain``; else at its nominal spot, on the support below)."""
    if not bodies:
        return np.zeros((0, 3))
    rest = np.array([rest_foot(leg, b) for b in bodies])
    if not cfg.stance_on_terrain:
        rest[:, 2] = np.maximum(rest[:, 2], terrain_zs(stairs, rest, ground_z) + FOOT_RADIUS_M)
        return rest
    f = footholds(stairs, rest, bodies[0].yaw, ground_z)  # every stance of a search faces one way
    if any(b.yaw != bodies[0].yaw for b in bodies):
        f = np.array([foothold(stairs, r, b.yaw, ground_z) for r, b in zip(rest, bodies, strict=True)])
    return np.column_stack([f[:, :2], f[:, 2] + FOOT_RADIUS_M])


def stance_rest_foot(
    leg: str, body: BodyPose, stairs: Staircase | None, cfg: PlanningConfig, ground_z: float = 0.0
) -> FloatArray:
    """Centre (odom) of ``leg``'s foot standing at ``body`` (:func:`stance_rest_feet`)."""
    return stance_rest_feet(leg, [body], stairs, cfg, ground_z)[0]


def stance_for(
    primitive: MovablePrimitive,
    leg: str,
    stairs: Staircase | None,
    cfg: PlanningConfig,
    d0_m: float = 0.0,
    foothold_free: Callable[[FloatArray], bool] | None = None,
    d_max_m: float | None = None,
    body_free: Callable[[BodyPose], bool] | None = None,
) -> PushSegment:
    """Body pose facing up the stairs that gives ``leg`` the longest, then widest-margin push.

    Searches the body's lateral offset (and ±6 cm along the stairs); the body stands about
    ``foot_ahead_m`` behind the contact point, posed on the terrain by :func:`stance_pose`
    (pitched on stairs). ``foothold_free(foot_centre)`` rejects stances whose front feet would
    stand in or under an object; ``body_free(body)`` those whose body would touch something.
    """
    left = primitive.direction_vec * (1.0 if primitive.direction is PushDirection.LEFT else -1.0)
    yaw = stairs.yaw if stairs is not None else math.atan2(left[1], left[0]) - math.pi / 2
    fwd = np.array([math.cos(yaw), math.sin(yaw)])
    lat = np.array([-fwd[1], fwd[0]])
    d_end = min(primitive.length_m if d_max_m is None else d_max_m, d0_m + cfg.max_push_segment_m)
    mid = push_points(primitive, [(d0_m + d_end) / 2], cfg)[0, :2]
    ground = primitive.path[0].bottom_z
    laterals = np.arange(-STANCE_LATERAL_RANGE_M, STANCE_LATERAL_RANGE_M + 0.001, STANCE_LATERAL_STEP_M)
    xys = [
        mid - (cfg.foot_ahead_m + ahead) * fwd + off * lat
        for ahead, off in itertools.product(STANCE_AHEAD_OFFSETS_M, laterals)
    ]
    bodies = stance_poses(stairs, xys, yaw, ground, cfg)
    # one batched IK rejects the stances that cannot reach the pre-contact point, the push start
    # or the lifted rest foot, before the per-stance checks
    p0 = push_points(primitive, [d0_m], cfg)[0]
    key_pts = np.array([p0, p0 - cfg.standoff_m * _unit(primitive)])
    lift = np.array([0.0, 0.0, cfg.lift_m])
    rests = stance_rest_feet(leg, bodies, stairs, cfg, ground)
    local = np.stack([b.to_body(np.vstack([key_pts, r + lift])) for b, r in zip(bodies, rests, strict=True)])
    _, m = leg_ik(leg, local.reshape(-1, 3))
    inward = cfg.max_inward_m + side(leg) * local.reshape(-1, 3)[:, 1]
    m = np.where(inward < 0, np.minimum(m, inward), m).reshape(len(bodies), 3)
    feasible = (m >= cfg.min_reach_margin_rad).all(axis=1)
    best: tuple[tuple[float, float], PushSegment] | None = None
    reasons: list[str] = []
    if not feasible.any():
        k = int(np.argmax(m.min(axis=1)))
        what = ("push start", "pre-contact point", "lifted rest foot")[int(np.argmin(m[k]))]
        raise UnreachableError(
            f"no body pose gives the {leg} leg this push: the {what} stays out of "
            f"reach (best margin {m[k].min():+.3f} rad < {cfg.min_reach_margin_rad})"
        )
    candidates = [bodies[int(k)] for k in np.flatnonzero(feasible)]
    front_feet = np.stack([stance_rest_feet(f, candidates, stairs, cfg, ground) for f in FRONT_LEGS], axis=1)
    for body, feet in zip(candidates, front_feet, strict=True):
        if foothold_free is not None and not all(foothold_free(f) for f in feet):
            continue
        if body_free is not None and not body_free(body):
            reasons.append("the body or a foot would touch an object or a wall")
            continue
        try:
            seg = reachable_segment(primitive, leg, body, cfg, d0_m, d_max_m=d_max_m, stairs=stairs)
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
#: a standing foot keeps this much (m) beyond its radius from every object box
FOOT_OBJECT_CLEARANCE_M = 0.02
#: the body is checked as this many boxes along its length (each at its height on the pitched body)
BODY_PIECES = 3
#: the walk into a stance is checked every this far (m) back along the stairs
STEP_IN_SAMPLE_M = 0.05
#: the walker refuses a foot that comes down on an object or touches one: on the walk in, every
#: foot sphere keeps this far (m) from every object box (about the boxes' error). Until session 25
#: the foot's centre kept it, so a sphere 2-3.6 cm off a box's side passed, and a can's side stopped
#: the fl foot on the step in (development seeds, gen-100-0059: the can's box within 7 mm)
WALK_FOOT_CLEARANCE_M = 0.02


def _body_boxes(xy: FloatArray, yaw: float, height: FloatArray, pitch: FloatArray) -> list[OrientedBox]:
    """The body of each pose (B) as BODY_PIECES boxes along it, grown by BODY_CLEARANCE_M, each
    centred at its height on the pitched body and tall enough to hold its slope."""
    length, width, tall = (np.array(BODY_SIZE_M) + 2 * BODY_CLEARANCE_M).tolist()
    piece = length / BODY_PIECES
    fwd = np.array([math.cos(yaw), math.sin(yaw)])
    out = []
    for (x, y), h, p in zip(xy, height, pitch, strict=True):
        slope = -math.tan(float(p))  # pitch < 0: the nose up
        for k in range(BODY_PIECES):
            off = (k + 0.5) * piece - length / 2
            c = np.array([x + off * fwd[0], y + off * fwd[1], float(h) + off * slope])
            out.append(OrientedBox(c, np.array([piece, width, tall + abs(slope) * piece]), yaw))
    return out


def body_clear_of(
    boxes: Sequence[OrientedBox],
    stairs: Staircase | None = None,
    ground_z: float | None = None,
    step_in_from_m: float | None = None,
) -> Callable[[BodyPose], bool]:
    """Test for a stance: the body intersects none of ``boxes`` (grown by BODY_CLEARANCE_M), where
    the walker holds it (:func:`_on_terrain`: a body over the front feet's support stands 11–20 cm
    too high where the hind feet are a tread lower), at the stance and, with ``step_in_from_m``,
    on the walk into it along the stairs from that far in front of the first riser (the executor's
    approach line, where stance changes move sideways: the body's nose sweeps over the lower
    treads, and met a 0.29 m can on tread 1 on the way to a stance that cleared it); no
    foot of the four stands in or on one (:func:`standing_feet`, FOOT_OBJECT_CLEARANCE_M clear),
    nor comes down on or touches one on that walk in (WALK_FOOT_CLEARANCE_M clear: a low box pushed along
    tread 1 lay in the front feet's way to the next object's stance, gen-100-0050);
    and with ``stairs`` the legs keep WALL_CLEARANCE_M from the staircase's walls."""
    size = np.array(BODY_SIZE_M) + 2 * BODY_CLEARANCE_M

    def free(body: BodyPose) -> bool:
        if stairs is not None and (stairs.wall_left or stairs.wall_right):
            x, y = stairs.to_stair([[body.x, body.y, 0.0]])[0, :2]
            y -= stairs.y_center_m
            room = stairs.width_m / 2 - ROBOT_HALF_WIDTH_M - WALL_CLEARANCE_M
            # the walls run beside the treads from the first riser on: a body standing in front
            # of the staircase may stand wide of them as long as its front stays short of them
            alongside = x + size[0] / 2 > 0.0
            if alongside and ((stairs.wall_left and y > room) or (stairs.wall_right and y < -room)):
                return False
        xy = np.array([[body.x, body.y]])
        if stairs is not None and step_in_from_m is not None:
            x0 = float(stairs.to_stair([[body.x, body.y, 0.0]])[0, 0])
            back = np.arange(0.0, max(x0 + step_in_from_m, 0.0), STEP_IN_SAMPLE_M)
            u = np.array([math.cos(stairs.yaw), math.sin(stairs.yaw)])
            xy = np.array([body.x, body.y]) - back[:, None] * u if len(back) else xy
        ground = 0.0 if ground_z is None else ground_z
        if not _bodies_clear(boxes, stairs, xy, body.yaw, ground):
            return False
        feet = standing_feet(body, stairs)
        if any(b.contains(feet, FOOT_RADIUS_M + FOOT_OBJECT_CLEARANCE_M).any() for b in boxes):
            return False
        return _walked_feet_clear(boxes, stairs, xy[1:], body.yaw, ground)

    return free


def _bodies_clear(
    boxes: Sequence[OrientedBox], stairs: Staircase | None, xy: FloatArray, yaw: float, ground_z: float
) -> bool:
    """No body standing at (x, y) (B, 2) heading ``yaw`` (where the walker holds it) touches a box."""
    height, pitch = _on_terrain(stairs, xy, yaw, ground_z)
    return not any(box_iou(mine, b) > 0.0 for mine in _body_boxes(xy, yaw, height, pitch) for b in boxes)


def _walked_feet_clear(
    boxes: Sequence[OrientedBox], stairs: Staircase | None, xy: FloatArray, yaw: float, ground_z: float
) -> bool:
    """No foot sphere comes within WALK_FOOT_CLEARANCE_M of a box at the bodies (B, 2) of a walk:
    the walker puts each foot on its foothold at every pose of the way."""
    if len(xy) == 0:
        return True
    walked = footholds(stairs, _feet_flat(xy, yaw).reshape(-1, 2), yaw, ground_z)
    walked[:, 2] += FOOT_RADIUS_M
    return not any(b.contains(walked, FOOT_RADIUS_M + WALK_FOOT_CLEARANCE_M).any() for b in boxes)


def straight_walk_clear(
    boxes: Sequence[OrientedBox],
    stairs: Staircase | None,
    start: tuple[float, float, float],
    goal: tuple[float, float, float],
    ground_z: float = 0.0,
) -> bool:
    """Whether a straight walk from ``start`` to ``goal`` ((x, y, yaw), odom) keeps the body and
    every foot clear of ``boxes`` as :func:`body_clear_of` checks a walk in (poses every
    STEP_IN_SAMPLE_M after the start; the goal is the stance, checked when it was chosen)."""
    (x0, y0, a0), (x1, y1, a1) = start, goal
    n = max(1, math.ceil(math.hypot(x1 - x0, y1 - y0) / STEP_IN_SAMPLE_M))
    turn = math.atan2(math.sin(a1 - a0), math.cos(a1 - a0))
    for k in range(1, n + 1):
        f = k / n
        xy = np.array([[x0 + f * (x1 - x0), y0 + f * (y1 - y0)]])
        yaw = a0 + f * turn
        if not _bodies_clear(boxes, stairs, xy, yaw, ground_z):
            return False
        if not _walked_feet_clear(boxes, stairs, xy, yaw, ground_z):
            return False
    return True


def preferred_leg(direction: PushDirection) -> str:
    """Pushing left is a right-leg sweep toward the centre, and vice versa."""
    return "fr" if direction is PushDirection.LEFT else "fl"


#: segments this close in length count as equally long when choosing the leg
SAME_LENGTH_M = 0.01


def _best(segs: list[PushSegment], primitive: MovablePrimitive, cfg: PlanningConfig) -> PushSegment:
    """The longest segment (within SAME_LENGTH_M), then the widest reach margin, with a bonus for
    the leg on the far side of the push."""
    longest = max(s.length_m for s in segs)
    pref = preferred_leg(primitive.direction)
    near = [s for s in segs if s.length_m >= longest - SAME_LENGTH_M]
    return max(near, key=lambda s: s.margin_rad + (cfg.leg_preference_rad if s.leg == pref else 0.0))


def select_leg(
    primitive: MovablePrimitive,
    body: BodyPose,
    cfg: PlanningConfig,
    d0_m: float = 0.0,
    d_max_m: float | None = None,
    stairs: Staircase | None = None,
) -> PushSegment:
    """The front leg covering the most of the push from this stance, then the largest margin."""
    segs: list[PushSegment] = []
    reasons: list[str] = []
    for leg in FRONT_LEGS:
        try:
            segs.append(reachable_segment(primitive, leg, body, cfg, d0_m, d_max_m=d_max_m, stairs=stairs))
        except UnreachableError as e:
            reasons.append(f"{leg}: {e.reason}")
    if not segs:
        raise UnreachableError("no front leg reaches the push from this stance — " + "; ".join(reasons))
    return _best(segs, primitive, cfg)


def choose_stance(
    primitive: MovablePrimitive,
    stairs: Staircase | None,
    cfg: PlanningConfig,
    d0_m: float = 0.0,
    foothold_free: Callable[[FloatArray], bool] | None = None,
    d_max_m: float | None = None,
    body_free: Callable[[BodyPose], bool] | None = None,
) -> PushSegment:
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
    return _best(segs, primitive, cfg)
