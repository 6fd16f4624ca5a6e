"""Front-leg reach (analytic 3-DoF IK of Spot's leg), leg selection and push segmentation."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hal.robot_description import robot_description
from pedipush.planning.settings import PlanningConfig
from pedipush.world.geometry import FloatArray

# Spot leg geometry from the robot description (configs/robot/): body frame x forward, y left, z up.
_LEG = robot_description().leg
HIP_X, HIP_Y = _LEG.hip_x, _LEG.hip_y
HIP_TO_HY_Y = _LEG.hip_to_hy_y
THIGH = np.array(_LEG.thigh)  # hy → knee in the thigh's (x, z) plane
SHANK = _LEG.shank_m  # knee → foot centre, straight down the shank
SHANK_CAPSULE_M = _LEG.shank_capsule_m  # the lower-leg capsule ends here (then the foot sphere)
SHANK_RADIUS_M = _LEG.shank_radius_m
#: samples along the lower-leg capsule for clearance checks: 2 cm apart, a tread nose between
#: two samples reads at most sqrt(r² + 1 cm²) − r = 2.4 mm farther than it is at contact (under
#: the 5 mm shin graze); 8 samples (4.3 cm apart) read up to 9 mm. Development seeds
#: (gen-100-0032): a shin pressing a nose at 46 N read 3.5 mm clear with 8, 1.7 with 16, 0.3 exact
SHANK_SAMPLES = 16
FOOT_RADIUS_M = _LEG.foot_radius_m  # the foot sphere (m); foot positions are its centre
LIMITS = np.array(robot_description().leg_limits)  # (3, 2) hx, hy, kn
STANDING = np.array(robot_description().standing_leg)
FRONT_LEGS = ("fl", "fr")
_L1 = float(np.hypot(*THIGH))
_ALPHA = math.atan2(THIGH[0], -THIGH[1])
#: reach margin of a point out of the leg's length (rad), lowered further by how far out it is
OUT_OF_REACH_RAD = -1.0
#: the reach table's cell (m): the planners search with it and verify with the exact IK
REACH_CELL_M = 0.01
#: the reach table's body-frame box (m): x and z ranges and the outward y bound hold the leg's whole
#: reach (hip ± 0.69 m); inward it ends this far past the max_inward_m allowance
REACH_TABLE_X_M = (-0.45, 1.0)
REACH_TABLE_Z_M = (-0.72, 0.30)
REACH_TABLE_Y_OUT_M = 0.80
REACH_TABLE_Y_IN_PAD_M = 0.01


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
    """Body pose in odom: (x, y, yaw), the body's height ``z`` and its ``pitch`` (rad).

    R = Rz(yaw) · Ry(pitch); pitch > 0 lowers the nose (Spot's convention), so a stance with the
    front feet on a higher tread has a negative pitch. Roll is ignored (stances face the stairs).
    """

    x: float
    y: float
    yaw: float
    z: float
    pitch: float = 0.0

    def rotation(self) -> FloatArray:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        cp, sp = math.cos(self.pitch), math.sin(self.pitch)
        return np.array([[c * cp, -s, c * sp], [s * cp, c, s * sp], [-sp, 0.0, cp]])

    def matrix(self) -> FloatArray:
        m = np.eye(4)
        m[:3, :3] = self.rotation()
        m[:3, 3] = (self.x, self.y, self.z)
        return m

    def to_body(self, points: npt.ArrayLike) -> FloatArray:
        p = np.atleast_2d(np.asarray(points, dtype=np.float64)) - [self.x, self.y, self.z]
        return np.asarray(p @ self.rotation())

    def to_odom(self, points: npt.ArrayLike) -> FloatArray:
        p = np.atleast_2d(np.asarray(points, dtype=np.float64))
        return np.asarray(p @ self.rotation().T + [self.x, self.y, self.z])

    def flat(self) -> BodyPose:
        """The same pose without pitch (nominal foot positions are laid out in this frame)."""
        return BodyPose(self.x, self.y, self.yaw, self.z)

    def shifted(self, delta_xy: npt.ArrayLike) -> BodyPose:
        d = np.asarray(delta_xy, dtype=np.float64)
        return BodyPose(self.x + float(d[0]), self.y + float(d[1]), self.yaw, self.z, self.pitch)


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


def leg_knee(leg: str, q: npt.ArrayLike) -> FloatArray:
    """Knee centres (N, 3) in the body frame for joint angles (N, 3) (the shank runs knee → foot)."""
    q = np.atleast_2d(np.asarray(q, dtype=np.float64))
    hx, hy = q[:, 0], q[:, 1]
    kx = np.cos(hy) * THIGH[0] + np.sin(hy) * THIGH[1]
    kz = -np.sin(hy) * THIGH[0] + np.cos(hy) * THIGH[1]
    lat = side(leg) * HIP_TO_HY_Y
    return np.column_stack([kx, np.cos(hx) * lat - np.sin(hx) * kz, np.sin(hx) * lat + np.cos(hx) * kz]) + hip_origin(
        leg
    )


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
    margin = np.where((excess > 0) | (short > 0), OUT_OF_REACH_RAD - excess - short, margin)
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

    def __init__(self, leg: str, cfg: PlanningConfig, cell_m: float = REACH_CELL_M, extra_rad: float = 0.0) -> None:
        self.leg, self.cell_m = leg, float(cell_m)
        # the leg's whole reach on its own side, plus the inward allowance
        y_in, y_out = -cfg.max_inward_m - REACH_TABLE_Y_IN_PAD_M, REACH_TABLE_Y_OUT_M
        y_lo, y_hi = (y_in, y_out) if leg == "fl" else (-y_out, -y_in)
        self.LO = np.array([REACH_TABLE_X_M[0], y_lo, REACH_TABLE_Z_M[0]])
        self.HI = np.array([REACH_TABLE_X_M[1], y_hi, REACH_TABLE_Z_M[1]])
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
    hx_, by = c * dx + s * dy, -s * dx + c * dy  # yaw frame, then undo the pitch (Ry)
    cp, sp = math.cos(body.pitch), math.sin(body.pitch)
    bx, bz = cp * hx_ - sp * dz, sp * hx_ + cp * dz
    x, y, z = bx - HIP_X, by - sd * HIP_Y, bz
    lat = sd * HIP_TO_HY_Y
    rho2 = y * y + z * z
    if rho2 <= lat * lat:
        return OUT_OF_REACH_RAD
    fz = -math.sqrt(rho2 - lat * lat)
    hx = (math.atan2(z, y) - math.atan2(fz, lat) + math.pi) % (2 * math.pi) - math.pi
    cos_k = (x * x + fz * fz - _L1**2 - SHANK**2) / (2 * _L1 * SHANK)
    if abs(cos_k) > 1.0:
        return OUT_OF_REACH_RAD - (abs(cos_k) - 1.0)
    kn = -math.acos(cos_k) - _ALPHA
    vx, vz = THIGH[0] - SHANK * math.sin(kn), THIGH[1] - SHANK * math.cos(kn)
    hy = (math.atan2(vz, vx) - math.atan2(fz, x) + math.pi) % (2 * math.pi) - math.pi
    m = min(
        hx - LIMITS[0, 0], LIMITS[0, 1] - hx, hy - LIMITS[1, 0], LIMITS[1, 1] - hy, kn - LIMITS[2, 0], LIMITS[2, 1] - kn
    )
    inward = cfg.max_inward_m + sd * by
    return float(min(m, inward) if inward < 0 else m)


_TABLES: dict[tuple[str, float, float, float], ReachTable] = {}


def reach_table(leg: str, cfg: PlanningConfig) -> ReachTable:
    """The process-wide cached ReachTable for a leg and the config's reach limits (~1 s to build)."""
    key = (leg, cfg.min_reach_margin_rad, cfg.max_inward_m, REACH_CELL_M)
    if key not in _TABLES:
        _TABLES[key] = ReachTable(leg, cfg)
    return _TABLES[key]


def check_reach(leg: str, body: BodyPose, points_odom: FloatArray, cfg: PlanningConfig, what: str) -> float:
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
            f"IK hx/hy/kn {np.round(q[0], 3).tolist()} rad, limits {LIMITS.tolist()})"
        )
    return float(m.min())


def standing_height() -> float:
    """Body height over the support at which the standing-pose foot sphere just touches it."""
    return FOOT_RADIUS_M - float(leg_fk("fl", STANDING)[0, 2])


def rest_foot(leg: str, body: BodyPose) -> FloatArray:
    """The foot centre (odom) in Spot's standing pose at ``body`` (laid out without the pitch:
    on stairs the walker puts each foot on the terrain below its nominal spot)."""
    return np.asarray(body.flat().to_odom(leg_fk(leg, STANDING))[0])


def shank_points(leg: str, body: BodyPose, feet_odom: npt.ArrayLike, n: int = SHANK_SAMPLES) -> FloatArray:
    """Points (N, n, 3) in odom along the lower leg (knee → the top of the foot sphere) for foot
    centres ``feet_odom`` (N, 3), from the IK at ``body``."""
    feet = np.atleast_2d(np.asarray(feet_odom, dtype=np.float64))
    q, _ = leg_ik(leg, body.to_body(feet))
    knee = body.to_odom(leg_knee(leg, q))
    s = np.linspace(0.0, SHANK_CAPSULE_M / SHANK, n)[None, :, None]
    return np.asarray(knee[:, None, :] + s * (feet - knee)[:, None, :])
