"""Foot path planning contract: approach → push → return, shared by the A* and OMPL planners."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt

from pedipush.planning.foot_path_collision import CollisionChecker, object_label, sample_polyline
from pedipush.planning.foot_path_smooth import cut_corners, path_length, shortcut, time_parameterise
from pedipush.planning.legs import (
    FOOT_RADIUS_M,
    SHANK,
    SHANK_RADIUS_M,
    BodyPose,
    PlanningError,
    ReachTable,
    UnreachableError,
    check_reach,
    reach_margin,
    reach_table,
    shank_points,
)
from pedipush.planning.settings import PlanningConfig
from pedipush.planning.stance import PushSegment, push_points, reachable_segment, select_leg, stance_rest_foot
from pedipush.world import MovablePrimitive, OrientedBox, Staircase, WorldModel
from pedipush.world.geometry import FloatArray

log = logging.getLogger(__name__)

CONTACT_TOL_M = 1e-3  # contact phases may touch; at most this much (numerical) penetration
#: free-flight paths are checked against the exact IK at points this far apart (m)
REACH_CHECK_STEP_M = 0.01
#: a search keeps the solids within foot radius + margin + this of its region (m)
NEAR_SOLIDS_PAD_M = 0.05
#: search grid scales (× grid_padding_m and grid_ceiling_m around start and goal), tried in order
SEARCH_SCALES = (1.0, 2.0)
#: the pre-contact gap shrinks to these fractions of standoff_m when a neighbour leaves less room
STANDOFF_FRACTIONS = (1.0, 0.75, 0.5, 0.3)
#: the shortest pre-contact gap keeps this much beyond the free-flight margin (m)
MIN_STANDOFF_BEYOND_MARGIN_M = 0.005
#: a plan's reported clearance is the minimum over its free-flight paths sampled this finely (m)
CLEARANCE_SAMPLE_M = 0.002


class NoPathError(PlanningError):
    """No collision-free foot path exists within the search region (or the time limit)."""


@dataclass(frozen=True)
class PlanningWorld:
    """What the planner needs of the world model: the staircase and every object's box."""

    staircase: Staircase | None
    boxes: dict[int, OrientedBox]
    ground_z: float | None = None

    @classmethod
    def from_world_model(cls, world: WorldModel, staircase_id: int | None = None) -> PlanningWorld:
        return cls(world.staircase(staircase_id), {o.id: o.box for o in world.objects()}, world.ground_z)

    def checker(self, cfg: PlanningConfig) -> CollisionChecker:
        return CollisionChecker.from_world(
            self.staircase,
            self.boxes,
            FOOT_RADIUS_M,
            self.ground_z,
            wall_height_m=cfg.wall_height_m,
            wall_thickness_m=cfg.wall_thickness_m,
        )

    def foothold_free(self, cfg: PlanningConfig) -> Callable[[FloatArray], bool]:
        """Test for a resting foot centre: touching its support, clear to lift straight up, the
        lifted foot at least margin + one voxel from the steps (room to start a search; the
        planning margin with the terrain stance model), and the foot, standing and lifted, at least
        margin + one voxel from every object (object boxes are estimates; the locomotion refuses a
        foothold on an object)."""
        checker = self.checker(cfg)
        objects = CollisionChecker.from_world(
            None,
            self.boxes,
            FOOT_RADIUS_M,
            wall_height_m=cfg.wall_height_m,
            wall_thickness_m=cfg.wall_thickness_m,
        )
        room = cfg.margin_m + cfg.voxel_m

        # footholds off the tread edges (the terrain stance model) stand 6 cm from a riser
        terrain_room = cfg.margin_m if cfg.stance_on_terrain else room

        def free(p: FloatArray) -> bool:
            lift = p + np.array([0.0, 0.0, cfg.lift_m])
            return (
                checker.is_free(lift, terrain_room)
                and objects.is_free(lift, room)
                and objects.is_free(p, room)
                and checker.segment_free(p, lift, -CONTACT_TOL_M, CONTACT_TOL_M)
            )

        return free


@dataclass(frozen=True)
class FootTrajectory:
    """Time-stamped foot-centre positions (odom) of one phase, starting and ending at rest."""

    phase: str  # "approach" | "push" | "return"
    times_s: FloatArray  # (K,)
    positions: FloatArray  # (K, 3)
    waypoints: FloatArray  # (W, 3) the smoothed polyline that was timed

    @property
    def duration_s(self) -> float:
        return float(self.times_s[-1])

    @property
    def length_m(self) -> float:
        return path_length(self.waypoints)

    def sample(self, t_s: float) -> FloatArray:
        """Foot position at phase time ``t_s`` (clamped to the phase)."""
        return np.array([np.interp(t_s, self.times_s, self.positions[:, a]) for a in range(3)])


@dataclass(frozen=True)
class FootPathPlan:
    planner: str
    leg: str
    body: BodyPose
    segment: PushSegment
    approach: FootTrajectory
    push: FootTrajectory
    retreat: FootTrajectory  # the return to the safe stance
    plan_time_s: float  # wall clock
    min_clearance_m: float  # foot sphere ↔ nearest solid over the free-flight parts
    reach_margin_rad: float
    expansions: int = 0  # A* expansions (0 for OMPL)
    plan_cpu_s: float = 0.0  # the planning thread's CPU time (not other threads, not waiting for a core)

    @property
    def phases(self) -> tuple[FootTrajectory, FootTrajectory, FootTrajectory]:
        return self.approach, self.push, self.retreat

    @property
    def length_m(self) -> float:
        return sum(p.length_m for p in self.phases)

    @property
    def next_body(self) -> BodyPose | None:
        """Stance for the primitive's next segment (None when this push reaches its end)."""
        return self.segment.next_body


class FootPathPlanner(Protocol):
    name: str

    def plan(
        self,
        world: PlanningWorld,
        target_id: int,
        primitive: MovablePrimitive,
        body: BodyPose,
        *,
        leg: str | None = None,
        d0_m: float = 0.0,
        d_max_m: float | None = None,
        foot_start: npt.ArrayLike | None = None,
    ) -> FootPathPlan: ...


@dataclass
class FreePath:
    points: FloatArray  # (K, 3) from a to b inclusive
    expansions: int = 0


class PlannerBase:
    """Phase construction, checks, smoothing and timing; subclasses search free-flight paths."""

    name = "base"

    def __init__(self, cfg: PlanningConfig | None = None) -> None:
        self.cfg = cfg or PlanningConfig()

    def reach_table(self, leg: str) -> ReachTable:
        """The leg's precomputed reachable set (built on first use per process, ~1 s)."""
        return reach_table(leg, self.cfg)

    # --------------------------------------------------------------- to implement
    def _search(
        self,
        a: FloatArray,
        b: FloatArray,
        checker: CollisionChecker,
        leg: str,
        body: BodyPose,
        lo: FloatArray,
        hi: FloatArray,
    ) -> FreePath | None:
        raise NotImplementedError

    # --------------------------------------------------------------- shared helpers
    def reach_ok(self, leg: str, body: BodyPose, points: FloatArray, checker: CollisionChecker) -> np.ndarray:
        """Can the leg hold its foot at ``points`` (N, 3): the exact IK reach test, and with the
        terrain stance model the lower leg clear of every solid of ``checker`` (for path checks;
        the A* grid uses the precomputed reach table and :meth:`shin_ok`)."""
        ok = np.asarray(reach_margin(leg, body, points, self.cfg) >= self.cfg.min_reach_margin_rad)
        if self.cfg.stance_on_terrain and ok.any():
            ok[ok] = self.shin_ok(leg, body, np.atleast_2d(points)[ok], checker)
        return ok

    def near_pad_m(self, checker: CollisionChecker) -> float:
        """How far around a search region solids matter: the foot sphere and margin, and with the
        shin checked (terrain stance model) the whole lower leg up to the knee."""
        pad = checker.foot_radius_m + self.cfg.margin_m + NEAR_SOLIDS_PAD_M
        return max(pad, SHANK + NEAR_SOLIDS_PAD_M) if self.cfg.stance_on_terrain else pad

    def shin_ok(self, leg: str, body: BodyPose, points: FloatArray, checker: CollisionChecker) -> np.ndarray:
        """Mask (N,) of foot centres whose lower-leg capsule (knee to foot, from the IK at ``body``)
        keeps clear of every solid but for the allowed graze ``shin_graze_m``: on steep stairs a
        foot reaching over the next tread brings the shin down onto that tread's nose, and the shin
        pressing there tips the tripod (the foot path must make the foot, not the shin, touch)."""
        pts = np.atleast_2d(np.asarray(points, dtype=np.float64))
        if not len(pts) or not checker.solids:
            return np.ones(len(pts), dtype=bool)
        shin = shank_points(leg, body, pts)
        d = checker.distances(shin.reshape(-1, 3)).min(axis=1).reshape(shin.shape[:2]).min(axis=1)
        return np.asarray(d >= SHANK_RADIUS_M - self.cfg.shin_graze_m)

    def segment_ok(self, a: FloatArray, b: FloatArray, checker: CollisionChecker, leg: str, body: BodyPose) -> bool:
        if not checker.segment_free(a, b, self.cfg.margin_m):
            return False
        return bool(self.reach_ok(leg, body, sample_polyline(np.array([a, b]), REACH_CHECK_STEP_M), checker).all())

    def _contact(self, what: str, a: FloatArray, b: FloatArray, checker: CollisionChecker) -> None:
        if not checker.segment_free(a, b, -CONTACT_TOL_M, step_m=CONTACT_TOL_M):
            pts = sample_polyline(np.array([a, b]), CONTACT_TOL_M)
            k = int(np.argmin(checker.clearance(pts)))
            label, c = checker.nearest(pts[k])
            raise NoPathError(
                f"{what} {np.round(a, 3).tolist()} → {np.round(b, 3).tolist()} would "
                f"penetrate {label} by {-c * 1000:.1f} mm"
            )

    def _free(
        self, what: str, a: FloatArray, b: FloatArray, checker: CollisionChecker, leg: str, body: BodyPose
    ) -> FreePath:
        for label, p in (("start", a), ("goal", b)):
            if not checker.is_free(p, self.cfg.margin_m):
                name, c = checker.nearest(p)
                raise NoPathError(
                    f"{what} {label} {np.round(p, 3).tolist()} is {c * 1000:.0f} mm from "
                    f"{name} (needs {self.cfg.margin_m * 1000:.0f} mm)"
                )
            check_reach(leg, body, p[None], self.cfg, f"{what} {label}")
        pad = self.cfg.grid_padding_m
        widest = max(SEARCH_SCALES)  # the region every search scale stays within
        up = np.array([0.0, 0.0, widest * self.cfg.grid_ceiling_m])
        region = (np.minimum(a, b) - widest * pad, np.maximum(a, b) + widest * pad + up)
        checker = checker.near(*region, self.near_pad_m(checker))
        if self.segment_ok(a, b, checker, leg, body):
            return FreePath(np.array([a, b]))
        for scale in SEARCH_SCALES:
            lo = np.minimum(a, b) - pad * scale
            hi = np.maximum(a, b) + pad * scale
            hi[2] = max(a[2], b[2]) + self.cfg.grid_ceiling_m * scale
            found = self._search(a, b, checker, leg, body, lo, hi)
            if found is not None:
                pts = shortcut(found.points, lambda p, q: self.segment_ok(p, q, checker, leg, body))
                pts = cut_corners(
                    pts, lambda path: self._polyline_ok(path, checker, leg, body), self.cfg.smoothing_passes
                )
                if not self._polyline_ok(pts, checker, leg, body):
                    raise NoPathError(f"{what}: {self.name} returned a path that fails the check")
                return FreePath(pts, found.expansions)
        raise NoPathError(
            f"{what}: {self.name} found no collision-free path {np.round(a, 3).tolist()} → {np.round(b, 3).tolist()}"
        )

    def _polyline_ok(self, path: FloatArray, checker: CollisionChecker, leg: str, body: BodyPose) -> bool:
        return checker.path_free(path, self.cfg.margin_m) and bool(
            self.reach_ok(leg, body, sample_polyline(path, REACH_CHECK_STEP_M), checker).all()
        )

    def _reverse(
        self, go: FreePath, back: FloatArray, pre: FloatArray, checker: CollisionChecker, leg: str, body: BodyPose
    ) -> FreePath | None:
        """The approach path backwards (behind the pushed object, then as it came), when free."""
        path = (
            np.vstack([back, go.points[::-1]]) if np.allclose(back, pre) else np.vstack([back, pre, go.points[-2::-1]])
        )
        if not self._polyline_ok(path, checker, leg, body):
            return None
        return FreePath(shortcut(path, lambda p, q: self.segment_ok(p, q, checker, leg, body)))

    def _standoff(self, p0: FloatArray, u: FloatArray, checker: CollisionChecker) -> float:
        """The configured pre-contact gap, shortened when a neighbour leaves less room behind."""
        for f in STANDOFF_FRACTIONS:
            d = max(self.cfg.standoff_m * f, self.cfg.margin_m + MIN_STANDOFF_BEYOND_MARGIN_M)
            if checker.is_free(p0 - d * u, self.cfg.margin_m):
                return d
        return self.cfg.standoff_m  # _free reports the blocked pre-contact point

    def _timed(self, phase: str, path: FloatArray) -> FootTrajectory:
        c = self.cfg
        t, pos = time_parameterise(path, c.foot_speed_m_s, c.foot_accel_m_s2, c.sample_dt_s)
        return FootTrajectory(phase, t, pos, path)

    # --------------------------------------------------------------- the contract
    def plan(
        self,
        world: PlanningWorld,
        target_id: int,
        primitive: MovablePrimitive,
        body: BodyPose,
        *,
        leg: str | None = None,
        d0_m: float = 0.0,
        d_max_m: float | None = None,
        foot_start: npt.ArrayLike | None = None,
    ) -> FootPathPlan:
        """Plan approach, push segment [d0, d1] (d1 ≤ ``d_max_m``) and return for one stance.

        Raises UnreachableError (with the reason) when the path leaves the leg's workspace and
        NoPathError when no collision-free path exists.
        """
        t0, cpu0 = time.perf_counter(), time.thread_time()
        c = self.cfg
        if target_id not in world.boxes:
            raise ValueError(f"target object {target_id} is not in the world ({sorted(world.boxes)})")
        stairs = world.staircase
        seg = (
            select_leg(primitive, body, c, d0_m, d_max_m, stairs=stairs)
            if leg is None
            else reachable_segment(primitive, leg, body, c, d0_m, d_max_m=d_max_m, stairs=stairs)
        )
        leg = seg.leg
        label = object_label(target_id)
        full = world.checker(c)
        before = full.with_solid(label, primitive.box_at(seg.d0_m))
        after = full.with_solid(label, primitive.box_at(seg.d1_m))
        u = primitive.direction_vec / np.linalg.norm(primitive.direction_vec)
        if foot_start is None:
            rest = stance_rest_foot(leg, body, world.staircase, c, world.ground_z or 0.0)
        else:
            rest = np.asarray(foot_start, dtype=np.float64).copy()
        lift = rest + np.array([0.0, 0.0, c.lift_m])
        p0, p1 = push_points(primitive, [seg.d0_m, seg.d1_m], c)
        standoff = self._standoff(p0, u, before)
        pre, back = p0 - standoff * u, p1 - standoff * u
        self._contact("lift-off", rest, lift, before)
        self._contact("engage", pre, p0, before)
        self._contact("push", p0, p1, full.without(label))
        self._contact("retreat", p1, back, after)
        go = self._free("approach", lift, pre, before, leg, body)
        ret = (self._reverse(go, back, pre, after, leg, body) if c.return_reuses_approach else None) or self._free(
            "return", back, lift, after, leg, body
        )
        approach = self._timed("approach", np.vstack([rest, go.points, p0]))
        push = self._timed("push", np.array([p0, p1]))
        retreat = self._timed("return", np.vstack([p1, ret.points, rest]))
        margin = min(check_reach(leg, body, tr.positions, c, f"{tr.phase} path") for tr in (approach, push, retreat))
        clear = min(
            float(before.clearance(sample_polyline(go.points, CLEARANCE_SAMPLE_M)).min()),
            float(after.clearance(sample_polyline(ret.points, CLEARANCE_SAMPLE_M)).min()),
        )
        dt, cpu = time.perf_counter() - t0, time.thread_time() - cpu0
        log.debug("%s: %s leg, push %.3f..%.3f m, %.1f ms", self.name, leg, seg.d0_m, seg.d1_m, dt * 1e3)
        return FootPathPlan(
            self.name, leg, body, seg, approach, push, retreat, dt, clear, margin, go.expansions + ret.expansions, cpu
        )


__all__ = [
    "FootPathPlan",
    "FootPathPlanner",
    "FootTrajectory",
    "NoPathError",
    "PlannerBase",
    "PlanningError",
    "PlanningWorld",
    "UnreachableError",
]
