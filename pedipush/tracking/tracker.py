"""Tracker: per-cycle visual association + ICP, push prediction, object filter, failure modes."""

from __future__ import annotations

import functools
import logging
import math
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, TypeVar, cast

import numpy as np
import numpy.typing as npt
from scipy.optimize import linear_sum_assignment

from pedipush.perception.boxes import seen_depth, stair_aligned_box
from pedipush.tracking.association import Assignment, GateTarget, associate
from pedipush.tracking.detection import Detection, union_box
from pedipush.tracking.object_filter import ObjectFilter
from pedipush.tracking.predictors import PushState, make_predictor
from pedipush.tracking.registration import merge_cloud, voxel_cap
from pedipush.tracking.settings import TrackingConfig
from pedipush.tracking.visibility import CameraModel, ReobservationRequest, reobservation_pose
from pedipush.world import (
    Movability,
    MovablePrimitive,
    ObjectStatus,
    OrientedBox,
    Staircase,
    TrackedObject,
    WorldModel,
)
from pedipush.world.geometry import SE2, FloatArray, rot2, wrap_angle

log = logging.getLogger(__name__)

F = TypeVar("F", bound=Callable[..., Any])

#: traces an object's movable primitives: (box, staircase, tread index, other objects' boxes,
#: sensor position or None) → primitives (perception's ``movable_primitives`` with its config)
PrimitiveTracer = Callable[
    [OrientedBox, Staircase, int, Sequence[OrientedBox], FloatArray | None], tuple[MovablePrimitive, ...]
]

#: a model box within this of its view's box (centre and every extent) keeps the view's primitives (m)
SAME_BOX_TOL_M = 0.01


#: a new cluster within this of an object under push (its predicted box) is part of the scene
#: the leg disturbs, not a new object (m)
PUSHED_OBJECT_MARGIN_M = 0.1
#: a smaller cluster whose centre lies this close inside a tracked box is a piece of it (m)
FRAGMENT_MARGIN_M = 0.02
#: extents of an object's merged cloud (ICP-aligned views, voxel-capped): percentiles trimming
#: less than one frame's (its stray points were averaged down by the voxel cap)
MERGED_EXTENT_PCT = (0.5, 99.5)
#: once pushed, an object's views may be this much taller than its views before any push (m):
#: a rigid object keeps its height, while a view taken against a wall or another object picks up
#: their points above it (a 0.20 m can pushed against a wall was tracked 0.46 m tall)
HEIGHT_GROWTH_TOL_M = 0.04
#: a height-bounded view keeps at least this many points, else it is used as it came
MIN_BOUNDED_POINTS = 20
#: once pushed, an object is as big as it was when its first push began: its model box may be this
#: much longer (stair x and y) than that footprint, and its views this much past the footprint plus
#: GROWN_CUT_MARGIN_M, before the excess is foreign (m). A can pushed against a box is one cluster
#: with it: kept whole, the box's model grew over both (0.21 → 0.51 m) and the can was lost
GROWTH_TOL_M = 0.05
#: ... and such a view is cut to that footprint, or the box, plus this (m): less than the reach of
#: a neighbour pressed against it
GROWN_CUT_MARGIN_M = 0.02
#: a box resting on a tread ends at most this far (m) past the riser behind it (the stairs'
#: estimate's error); boxes turned more than RISER_MAX_TURN_RAD off the stairs are left as they are
RISER_TOL_M = 0.02
RISER_MAX_TURN_RAD = 0.35
#: what stays of a box cut at its riser, at least (m along the stairs)
RISER_MIN_DEPTH_M = 0.05
#: the excess of a grown view is a detection of its own when it is this wide at least, across and
#: along (m; objects are ≥ 12 cm): else a sliver, dropped
MIN_PART_SIZE_M = 0.08
#: a view's box deeper (stair x) than its own points by more than this was completed behind a
#: hidden top: perception guessed its depth from its lateral size (m)
COMPLETED_DEPTH_TOL_M = 0.01


def _locked(fn: F) -> F:
    @functools.wraps(fn)
    def wrapper(self: Tracker, *args: Any, **kwargs: Any) -> Any:
        with self._lock:
            return fn(self, *args, **kwargs)

    return cast(F, wrapper)


#: a detection whose footprint is below this share of the tracked box's is a partial view
FRAGMENT_AREA = 0.5
#: an unmatched detection with this share of its footprint inside a tracked object's is a piece
#: of that object, never a new one (development seeds, gen-100-0011: a frame's second cluster,
#: 0.63 of the frame's footprint and half inside it, became a phantom that took the push's way)
PIECE_COVER = 0.4


#: once an object has been pushed, an unmatched cluster this close (footprint gap, m) to the view
#: it matched in the same frame is a piece of that view when the two together are no larger than
#: PIECE_UNION_MAX_M on each stair axis: a pushed, turned hollow frame is seen from a new side as
#: two or three clusters of its bars (development seeds, gen-100-0013: 7.7 cm apart; gen-100-0023:
#: three pieces), and each extra piece became an object in the push's way
PIECE_GAP_M = 0.08
#: ... the largest object footprint the scene distribution holds, turned (a 0.45 m crate at 20°)
PIECE_UNION_MAX_M = 0.5
#: an unmatched cluster shorter than this along and across the stairs (m) never becomes an object:
#: the smallest the robot handles is a 12 cm can, and such clusters were a frame's lone corner bar
#: or a sliver beside a pushed can, taken for objects in the push's way (development seeds,
#: gen-100-0059: 4 × 4 cm; gen-200-0043: 7 × 6 cm). It may still update a tracked object.
MIN_NEW_OBJECT_M = 0.08


def _rect_gap(a: FloatArray, b: FloatArray) -> float:
    """Distance between two rectangles (x_lo, y_lo, x_hi, y_hi); 0 when they overlap."""
    dx = max(0.0, max(a[0], b[0]) - min(a[2], b[2]))
    dy = max(0.0, max(a[1], b[1]) - min(a[3], b[3]))
    return float(np.hypot(dx, dy))


def _overlap_pairs(
    a: Assignment, rects: Sequence[FloatArray], det_rects: Sequence[FloatArray], threshold: float | None
) -> tuple[list[tuple[int, int, str]], list[int], list[int]]:
    """After association: a target and a detection both left unmatched whose footprints (stair
    frame) overlap by ``threshold`` of the smaller one are the same object (objects never
    interpenetrate), matched "overlap" by optimal assignment. A pushed frame re-seen 10 cm off its
    model has IoU 0.19 with it: it became a second object over the first (development seeds,
    gen-100-0023). Returns all pairs and the targets and detections still unmatched."""
    pairs = list(a.pairs)
    free_t, free_d = list(a.unmatched_targets), list(a.unmatched_detections)
    if threshold is None or not free_t or not free_d:
        return pairs, free_t, free_d
    score = np.array(
        [[max(_cover(det_rects[d], rects[t]), _cover(rects[t], det_rects[d])) for d in free_d] for t in free_t]
    )
    score[score < threshold] = 0.0
    rows, cols = linear_sum_assignment(-score)
    hit = [(free_t[r], free_d[c]) for r, c in zip(rows, cols, strict=True) if score[r, c] > 0]
    pairs += [(t, d, "overlap") for t, d in hit]
    hit_t, hit_d = {t for t, _ in hit}, {d for _, d in hit}
    return pairs, [t for t in free_t if t not in hit_t], [d for d in free_d if d not in hit_d]


def _fragment(det: OrientedBox, tracked: OrientedBox) -> bool:
    return float(det.size[0] * det.size[1]) < FRAGMENT_AREA * float(tracked.size[0] * tracked.size[1])


#: a detection holding at least this share of the footprints of two or more tracked objects is
#: their clusters merged into one (objects a few cm apart: DBSCAN bridges the gap)
MERGED_COVER = 0.6
#: ... unless those objects' footprints overlap each other by this share (one is a piece of the other)
SPLIT_MAX_OVERLAP = 0.3
#: a split part with fewer points than this is dropped (a sliver of the neighbour's cloud)
MIN_SPLIT_POINTS = 30


def _same_box(a: OrientedBox, b: OrientedBox) -> bool:
    return bool(np.abs(a.center - b.center).max() <= SAME_BOX_TOL_M and np.abs(a.size - b.size).max() <= SAME_BOX_TOL_M)


def _rect(box: OrientedBox, stairs: Staircase | None) -> FloatArray:
    """(x_lo, y_lo, x_hi, y_hi) of the box's footprint in the stair frame (odom without stairs)."""
    fp = box.footprint()
    if stairs is not None:
        fp = stairs.to_stair(np.column_stack([fp, np.zeros(4)]))[:, :2]
    return np.array([fp[:, 0].min(), fp[:, 1].min(), fp[:, 0].max(), fp[:, 1].max()])


def riser_bounded(box: OrientedBox, stairs: Staircase | None) -> OrientedBox:
    """``box`` cut at the riser behind the tread it rests on (stair-frame x = k·run for tread k,
    0 for the ground in front of the stairs), its front kept: an object on a tread cannot reach
    into the next step, so what its box holds past that riser is the riser, the tread above or
    something on it, joined to its cluster or its merged cloud. Left as it is: a box on the top
    landing or beside the treads, one turned across the stairs, one wholly past the riser (on the
    wrong tread). On 60 development layouts it changed 7 trials' trajectories and no outcome
    (docs/results/dev-s25)."""
    if stairs is None:
        return box
    k = round((box.bottom_z - float(stairs.origin[2])) / stairs.rise_m)
    last = stairs.total_steps if stairs.total_steps is not None else stairs.steps_seen
    if k < 0 or k >= last:
        return box
    centre = stairs.to_stair(box.center[None, :])[0]
    if abs(centre[1] - stairs.y_center_m) > stairs.width_m / 2:
        return box
    excess = float(_rect(box, stairs)[2]) - k * stairs.run_m
    turn = wrap_angle(box.yaw - stairs.yaw)
    ax = 0 if abs(math.cos(turn)) >= abs(math.sin(turn)) else 1  # the box axis nearest the stairs' x
    along = abs(math.cos(turn)) if ax == 0 else abs(math.sin(turn))
    if excess <= RISER_TOL_M or along < math.cos(RISER_MAX_TURN_RAD):
        return box
    cut = (excess - RISER_TOL_M) / along
    if box.size[ax] - cut < RISER_MIN_DEPTH_M:
        return box
    axis = (
        np.array([math.cos(box.yaw), math.sin(box.yaw), 0.0])
        if ax == 0
        else np.array([-math.sin(box.yaw), math.cos(box.yaw), 0.0])
    )
    up_stairs = 1.0 if axis[:2] @ np.array([math.cos(stairs.yaw), math.sin(stairs.yaw)]) > 0 else -1.0
    size = box.size.copy()
    size[ax] -= cut
    return OrientedBox(box.center - up_stairs * axis * cut / 2, size, box.yaw)


def _shed(bounded: OrientedBox, cloud: FloatArray) -> FloatArray:
    """The model points within GROWN_CUT_MARGIN_M of a cut box (all of them when fewer than
    MIN_BOUNDED_POINTS would stay)."""
    keep = bounded.contains(cloud, margin_m=GROWN_CUT_MARGIN_M) if len(cloud) else np.zeros(0, dtype=bool)
    return cloud[keep] if int(keep.sum()) >= MIN_BOUNDED_POINTS else cloud


def _cover(inner: FloatArray, outer: FloatArray) -> float:
    """Share of rectangle ``inner``'s area inside rectangle ``outer``."""
    w = max(0.0, min(inner[2], outer[2]) - max(inner[0], outer[0]))
    h = max(0.0, min(inner[3], outer[3]) - max(inner[1], outer[1]))
    area = (inner[2] - inner[0]) * (inner[3] - inner[1])
    return float(w * h / area) if area > 0 else 0.0


def _rect_distance(xy: FloatArray, rect: FloatArray) -> FloatArray:
    """Distance (N,) of stair-frame points (N, 2) to a rectangle (0 inside)."""
    dx = np.maximum(np.maximum(rect[0] - xy[:, 0], xy[:, 0] - rect[2]), 0.0)
    dy = np.maximum(np.maximum(rect[1] - xy[:, 1], xy[:, 1] - rect[3]), 0.0)
    return np.asarray(np.hypot(dx, dy))


def _densest_window(
    xy: FloatArray, outer: FloatArray, rect: FloatArray, size: FloatArray, tol_m: float
) -> npt.NDArray[np.bool_] | None:
    """Mask of the points (stair frame, (N, 2)) in the window of ``size`` (along, across) that
    holds the most of them, on each axis where the view (``outer``) is more than ``tol_m`` longer
    than ``size``; among windows holding as many (within 5 %), the one nearest the tracked box
    ``rect``. None when no axis is that long."""
    keep = np.ones(len(xy), dtype=bool)
    cut = False
    for ax in (0, 1):
        if outer[ax + 2] - outer[ax] <= size[ax] + tol_m:
            continue
        cut = True
        v = np.sort(xy[:, ax])
        counts = np.searchsorted(v, v + size[ax], side="right") - np.arange(len(v))
        good = np.flatnonzero(counts >= 0.95 * counts.max())
        want = (rect[ax] + rect[ax + 2]) / 2 - size[ax] / 2
        lo = float(v[good[np.argmin(np.abs(v[good] - want))]])
        keep &= (xy[:, ax] >= lo) & (xy[:, ax] <= lo + size[ax])
    return keep if cut else None


def _beside_another(
    xy: FloatArray, outer: FloatArray, rects: Sequence[FloatArray], o: int
) -> npt.NDArray[np.bool_] | None:
    """Mask of the points within GROWN_CUT_MARGIN_M of tracked box ``rects[o]`` when the view
    (``outer``) reaches more than GROWTH_TOL_M past it and most of the points past it lie in
    another tracked box (within GROWN_CUT_MARGIN_M); else None."""
    g = rects[o] + np.array([-GROWTH_TOL_M, -GROWTH_TOL_M, GROWTH_TOL_M, GROWTH_TOL_M])
    if outer[0] >= g[0] and outer[1] >= g[1] and outer[2] <= g[2] and outer[3] <= g[3]:
        return None
    inside = _rect_distance(xy, rects[o]) <= GROWN_CUT_MARGIN_M
    others = [r for k, r in enumerate(rects) if k != o]
    if not others or inside.all():
        return None
    near = np.min([_rect_distance(xy[~inside], r) for r in others], axis=0) <= GROWN_CUT_MARGIN_M
    return inside if near.mean() >= 0.5 else None


@dataclass
class _Track:
    filter: ObjectFilter
    push: PushState | None = None  # push in progress
    pending: PushState | None = None  # finished push awaiting visual confirmation
    missed: int = 0
    visual_updates: int = 0
    reported: bool = False  # lost / off_staircase already reported
    reobserve: ReobservationRequest | None = None
    height_m: float | None = None  # tallest view before any push (what confident views showed)
    depth_m: float | None = None  # deepest view (stair x) that saw the top face, not a completed guess
    pushed: bool = False
    footprint_m: FloatArray | None = None  # model box (along, lateral) when the first push began


@dataclass(frozen=True)
class TrackingReport:
    """What one perception cycle changed."""

    stamp_s: float
    #: (object id, "iou" | "containment" | "gate" | "overlap" | "during_push" | "partial")
    matched: tuple[tuple[int, str], ...] = ()
    created: tuple[int, ...] = ()
    lost: tuple[tuple[int, str], ...] = ()  # reported once per loss, with the reason
    off_staircase: tuple[tuple[int, str], ...] = ()
    reobserve: tuple[ReobservationRequest, ...] = ()
    prediction_errors_m: tuple[tuple[int, float], ...] = ()  # predicted vs visual, per push
    icp_rejected: tuple[int, ...] = ()


@dataclass
class _Report:
    matched: list[tuple[int, str]] = field(default_factory=list)
    created: list[int] = field(default_factory=list)
    lost: list[tuple[int, str]] = field(default_factory=list)
    off: list[tuple[int, str]] = field(default_factory=list)
    reobserve: list[ReobservationRequest] = field(default_factory=list)
    errors: list[tuple[int, float]] = field(default_factory=list)
    rejected: list[int] = field(default_factory=list)

    def freeze(self, stamp_s: float) -> TrackingReport:
        return TrackingReport(
            stamp_s,
            tuple(self.matched),
            tuple(self.created),
            tuple(self.lost),
            tuple(self.off),
            tuple(self.reobserve),
            tuple(self.errors),
            tuple(self.rejected),
        )


class Tracker:
    """Owns every object-state change in the WorldModel (Algorithm 1's UpdateWorldModel*).

    Per perception cycle (``update``):

    1. Target box per object: its predicted box after a push, else its last box.
    2. Association (``association.associate``): optimal assignment on yaw-aligned IoU ≥
       ``iou_threshold`` (primary), then intersection over the smaller box ≥
       ``containment_threshold`` (a face-only view inside a full box), then — only for an
       object with a pending push prediction and only if ``gate_enabled`` — the fallback
       gate: detection centre within χ² ``gate_chi2`` of the object filter, volume ratio ≥
       ``gate_min_volume_ratio``. Then a target and a detection both still unmatched whose
       footprints overlap by ``overlap_threshold`` of the smaller one are matched ("overlap":
       objects never interpenetrate), and unmatched clusters beside the view a pushed object
       matched join that view (PIECE_GAP_M, PIECE_UNION_MAX_M: a frame's bars seen apart).
    3. Match → ICP merge seeded by the predicted displacement (rejected ICP: the cloud restarts
       from the new view and the box is the detection's), box refit in the stair frame,
       filter update, status ``visible`` (``off_staircase`` when the box sits past an open
       edge), prediction error recorded. Unmatched cluster → new object.
    4. Unmatched object: not counted while a push is on it. Target out of view (camera model
       + frame pose) with a pending prediction → ``predicted`` + one re-observation pose.
       Target in view but missing ``lost_after_frames`` cycles → ``off_staircase`` when the
       prediction reached an open edge, else ``lost``; reported once, with the reason.

    ``update`` runs once per perception cycle; the executor signals pushes through
    ``begin_push`` / ``contact`` / ``end_push`` / ``mark_static``. ``camera`` (with the frame's
    sensor pose) enables the visibility-based failure modes; without it every object is
    assumed in view and no re-observation pose can be computed. ``primitives`` (perception's
    tracer) traces an object's push primitives again when its model box differs from the view's
    (without it, the view's primitives are kept). Public methods hold one lock,
    so a perception worker and the executor may call them from different threads.
    """

    def __init__(
        self,
        world: WorldModel,
        cfg: TrackingConfig | None = None,
        camera: CameraModel | None = None,
        primitives: PrimitiveTracer | None = None,
    ) -> None:
        self.world = world
        self.cfg = cfg or TrackingConfig()
        self.camera = camera
        self._trace = primitives
        self._sensor_xyz: FloatArray | None = None
        self.predictor = make_predictor(self.cfg.predictor, self.cfg.foot_contact_offset_m)
        self._tracks: dict[int, _Track] = {}
        self.prediction_errors: dict[int, list[float]] = {}
        self._lock = threading.RLock()

    # ------------------------------------------------------------------ frames
    def _stairs(self) -> Staircase | None:
        return self.world.staircase()

    def _xy(self, point: npt.ArrayLike) -> FloatArray:
        """Odom point → the filter's plane (stair-frame x, y; odom x, y without a staircase)."""
        s = self._stairs()
        p = np.asarray(point, dtype=np.float64)
        return s.to_stair(p)[0, :2] if s is not None else p[:2].copy()

    def _dxy(self, delta: npt.ArrayLike) -> FloatArray:
        s = self._stairs()
        d = np.asarray(delta, dtype=np.float64)[:2]
        return d @ rot2(s.yaw) if s is not None else d.copy()

    def _track(self, obj: TrackedObject) -> _Track:
        t = self._tracks.get(obj.id)
        if t is None:
            c = self.cfg
            t = _Track(
                ObjectFilter(
                    self._xy(obj.box.center),
                    c.filter_initial_sigma_m,
                    c.filter_measurement_sigma_m,
                    c.filter_idle_sigma_m,
                    c.filter_push_sigma_per_m,
                )
            )
            self._tracks[obj.id] = t
        return t

    def reobservation_request(self, object_id: int) -> ReobservationRequest | None:
        t = self._tracks.get(object_id)
        return t.reobserve if t is not None else None

    def reobservation_pose(self, object_id: int) -> SE2 | None:
        """Body pose (odom) to re-observe an object predicted out of view, when one was found."""
        r = self.reobservation_request(object_id)
        return None if r is None else SE2(r.x, r.y, r.yaw)

    def visual_update_count(self, object_id: int) -> int:
        """Visual updates applied to the object so far (the executor waits for the next one)."""
        t = self._tracks.get(object_id)
        return t.visual_updates if t is not None else 0

    def _beyond_edge(self, box: OrientedBox) -> bool:
        """Box centre laterally outside its tread (it cannot rest there: it fell off)."""
        s = self._stairs()
        if s is None or (s.wall_left and s.wall_right):
            return False
        c = s.to_stair(box.center)[0]
        lo, hi = s.lateral_extent(max(s.tread_index_at(float(c[0])), 1))
        return bool((c[1] > hi and not s.wall_left) or (c[1] < lo and not s.wall_right))

    # ------------------------------------------------------------------ perception cycle
    @_locked
    def observe(
        self,
        staircase: Staircase | None,
        ground_z: float | None,
        detections: Sequence[Detection],
        stamp_s: float,
        sensor_pose: FloatArray | None = None,
    ) -> TrackingReport:
        """One perception frame into the world model — the one path that seeds and updates it: the
        staircase and ground estimate, then :meth:`update` with the frame's detections (on an
        empty world model every detection becomes a new object)."""
        if staircase is not None:
            self.world.set_staircase(staircase)
        if ground_z is not None:
            self.world.set_ground(ground_z)
        return self.update(detections, stamp_s, sensor_pose)

    @_locked
    def update(
        self, detections: Sequence[Detection], stamp_s: float, sensor_pose: FloatArray | None = None
    ) -> TrackingReport:
        """Associate this cycle's detections, merge matches, create new objects, age misses."""
        rep = _Report()
        self._sensor_xyz = None if sensor_pose is None else np.asarray(sensor_pose, dtype=np.float64)[:3, 3]
        objs = list(self.world.objects())  # off_staircase ones too: they absorb their clusters
        tracks = [self._track(o) for o in objs]
        for t in tracks:
            t.filter.predict()
        targets = [o.predicted_box or o.box for o in objs]
        rects = [_rect(b, self._stairs()) for b in targets]  # footprints in the stair frame
        detections, cut = self._split_grown(self._split_merged(detections, rects), tracks, targets, rects)
        gates = [
            GateTarget(t.filter.mean, t.filter.covariance)
            if self.cfg.gate_enabled and (t.pending is not None or t.push is not None)
            else None
            for t in tracks
        ]
        det_xy = [self._xy(d.box.center) for d in detections]
        a = associate(
            targets,
            [d.box for d in detections],
            self.cfg.iou_threshold,
            gates,
            det_xy,
            self.cfg.gate_chi2,
            self.cfg.gate_min_volume_ratio,
            self.cfg.containment_threshold,
            self.cfg.containment_margin_m,
        )
        det_rects = [_rect(d.box, self._stairs()) for d in detections]
        pairs, free_t, free_d = _overlap_pairs(a, rects, det_rects, self.cfg.overlap_threshold)
        views, unmatched = self._join_pieces(detections, det_rects, pairs, free_d, cut, tracks)
        for ti, di, how in pairs:
            self._visual_update(objs[ti], tracks[ti], targets[ti], views[di], how, stamp_s, rep)
        for di in unmatched:
            self._new_object(detections[di], stamp_s, rep)
        for ti in free_t:
            self._missed(objs[ti], tracks[ti], targets[ti], sensor_pose, rep)
        return rep.freeze(stamp_s)

    def _split_merged(self, detections: Sequence[Detection], rects: Sequence[FloatArray]) -> list[Detection]:
        """A detection that holds most of the footprints of two or more tracked objects is their
        clusters merged (objects a few cm apart): its points go to the nearest tracked box, and
        each part becomes a detection of its own. Kept whole, the merged box would replace one
        object's model (a box grown over both) and leave the other unseen, then lost. ``rects``:
        the tracked boxes' footprints (:func:`_rect`)."""
        s = self._stairs()
        out: list[Detection] = []
        for det in detections:
            outer = _rect(det.box, s)
            inside = [i for i, r in enumerate(rects) if _cover(r, outer) >= MERGED_COVER]
            side_by_side = all(_cover(rects[i], rects[j]) < SPLIT_MAX_OVERLAP for i in inside for j in inside if i != j)
            if len(inside) < 2 or not side_by_side:  # one inside the other: a fragment, not a neighbour
                out.append(det)
                continue
            xy = det.points[:, :2] if s is None else s.to_stair(det.points)[:, :2]
            nearest = np.argmin(np.stack([_rect_distance(xy, rects[i]) for i in inside]), axis=0)
            parts = [det.points[nearest == k] for k in range(len(inside))]
            kept = [p for p in parts if len(p) >= MIN_SPLIT_POINTS]
            log.debug(
                "cluster %s split into %d parts over objects %s",
                np.round(det.box.center, 2).tolist(),
                len(kept),
                inside,
            )
            for pts in kept:
                box, _, _ = stair_aligned_box(pts, s, self.world.ground_z, yaw=det.box.yaw)
                out.append(Detection(box, pts))  # its primitives were the merged box's: the object keeps its own
        return out

    def _join_pieces(
        self,
        detections: Sequence[Detection],
        det_rects: Sequence[FloatArray],
        pairs: Sequence[tuple[int, int, str]],
        unmatched: Sequence[int],
        cut: set[int],
        tracks: Sequence[_Track],
    ) -> tuple[list[Detection], list[int]]:
        """Unmatched clusters within PIECE_GAP_M of the view a pushed object matched, and no larger
        with it than PIECE_UNION_MAX_M, join that view (nearest first; a view keeps joining
        pieces while they fit): the object's points, never a new object in its own way. Parts
        ``cut`` off a view as foreign (:meth:`_split_grown`) never join back.
        ``det_rects``: the detections' footprints. Returns the detections (joined views replaced)
        and the clusters still unmatched."""
        s = self._stairs()
        views = list(detections)
        owners = [di for ti, di, _ in pairs if tracks[ti].pushed and tracks[ti].push is None]
        rects = {di: det_rects[di] for di in owners}
        left = [d for d in unmatched if d in cut]
        for dj in sorted(
            (d for d in unmatched if d not in cut),
            key=lambda d: min((_rect_gap(det_rects[d], r) for r in rects.values()), default=np.inf),
        ):
            piece = det_rects[dj]
            fits = []
            for di, r in rects.items():
                union = np.concatenate([np.minimum(r[:2], piece[:2]), np.maximum(r[2:], piece[2:])])
                if _rect_gap(r, piece) <= PIECE_GAP_M and (union[2:] - union[:2]).max() <= PIECE_UNION_MAX_M:
                    fits.append((_rect_gap(r, piece), di))
            if not fits:
                left.append(dj)
                continue
            di = min(fits)[1]
            view, extra = views[di], detections[dj]
            log.debug(
                "cluster %s joins the view %s of a pushed object (%.3f m apart)",
                np.round(extra.box.size, 2).tolist(),
                np.round(view.box.size, 2).tolist(),
                min(fits)[0],
            )
            # its primitives were the view's alone: the object's are traced again from its model
            views[di] = Detection(
                union_box(view.box, extra.box), np.vstack([view.points, extra.points]), view.static, view.reason
            )
            rects[di] = _rect(views[di].box, s)
        return views, sorted(left)

    def _split_grown(
        self,
        detections: Sequence[Detection],
        tracks: Sequence[_Track],
        targets: Sequence[OrientedBox],
        rects: Sequence[FloatArray],
    ) -> tuple[list[Detection], set[int]]:
        """A view of one tracked object that holds a neighbour too (an object pushed against it,
        or one the tracker lost) is cut to the object; the rest is a detection of its own (it may
        match the neighbour, or be a new object) or, a sliver, dropped. A pushed object's view
        holds a neighbour when it is more than GROWN_CUT_MARGIN_M + GROWTH_TOL_M (7 cm) larger
        (stair x or y) than the object was when its first push began; it keeps the points in the
        window of that size plus GROWN_CUT_MARGIN_M that holds the most of them, wherever the
        prediction put the object.
        Before any push, a view past the object's box may show faces not seen before: it is cut
        to the box (plus GROWN_CUT_MARGIN_M) only when most of the points past it lie in another
        tracked object's box. ``rects``: the targets' footprints (:func:`_rect`). Returns the
        detections and the indices of the parts cut off (foreign to the object: never joined back)."""
        s = self._stairs()
        out: list[Detection] = []
        cut: set[int] = set()
        for det in detections:
            outer = _rect(det.box, s)
            owners = [i for i, t in enumerate(tracks) if t.push is None and _cover(rects[i], outer) >= MERGED_COVER]
            if len(owners) != 1:
                out.append(det)
                continue
            o, t = owners[0], tracks[owners[0]]
            xy = det.points[:, :2] if s is None else s.to_stair(det.points)[:, :2]
            if t.pushed and t.footprint_m is not None:
                inside = _densest_window(xy, outer, rects[o], t.footprint_m + GROWN_CUT_MARGIN_M, GROWTH_TOL_M)
            else:
                inside = _beside_another(xy, outer, rects, o)
            if inside is None or int(inside.sum()) < MIN_BOUNDED_POINTS:
                out.append(det)
                continue
            rest = det.points[~inside]
            own, _, _ = stair_aligned_box(det.points[inside], s, self.world.ground_z, yaw=det.box.yaw)
            out.append(Detection(own, det.points[inside], det.static, det.reason))
            part = stair_aligned_box(rest, s, self.world.ground_z, yaw=det.box.yaw)[0] if len(rest) else None
            big = part is not None and len(rest) >= MIN_SPLIT_POINTS and float(part.size[:2].min()) >= MIN_PART_SIZE_M
            log.debug(
                "view %s of object %s cut to it: %d points past it %s",
                np.round(det.box.size, 2).tolist(),
                np.round(targets[o].size, 2).tolist(),
                len(rest),
                "kept as a detection of their own" if big else "dropped",
            )
            if big and part is not None:
                cut.add(len(out))
                out.append(Detection(part, rest))
        return out, cut

    def _footprint_bounded(
        self, t: _Track, box: OrientedBox, view: OrientedBox, cloud: FloatArray
    ) -> tuple[OrientedBox, FloatArray]:
        """A pushed object's model box (a union of its views and its merged cloud) longer (along
        or across) than the footprint it had when its first push began plus GROWTH_TOL_M is cut
        to that length on that axis: the window that holds this view, nearest the union's
        middle (a view longer than it keeps its front, towards the robot). The merged points
        outside are shed: misregistered views smear the merged cloud, and a union keeps every
        smear for good."""
        if t.footprint_m is None:
            return box, cloud
        cap = t.footprint_m + GROWTH_TOL_M
        if not (box.size[:2] > cap).any():
            return box, cloud
        rot = rot2(box.yaw)
        u_mid, v_mid = box.center[:2] @ rot, view.center[:2] @ rot  # box-frame (along, across)
        mid = u_mid.copy()
        size = box.size.copy()
        for ax in (0, 1):
            if box.size[ax] <= cap[ax]:
                continue
            half_v, half_c = view.size[ax] / 2, cap[ax] / 2
            if view.size[ax] >= cap[ax]:
                mid[ax] = v_mid[ax] - half_v + half_c if ax == 0 else v_mid[ax]
            else:  # the window holds the view: its middle within half_c - half_v of the view's
                mid[ax] = float(np.clip(u_mid[ax], v_mid[ax] - (half_c - half_v), v_mid[ax] + (half_c - half_v)))
            size[ax] = cap[ax]
        xy = rot @ mid
        bounded = OrientedBox(np.array([xy[0], xy[1], box.center[2]]), size, box.yaw)
        kept = _shed(bounded, cloud)
        log.debug(
            "model box %s past its footprint %s: cut to %s around the view %s, %d merged points shed",
            np.round(box.size[:2], 2).tolist(),
            np.round(t.footprint_m, 2).tolist(),
            np.round(size[:2], 2).tolist(),
            np.round(view.size[:2], 2).tolist(),
            len(cloud) - len(kept),
        )
        return bounded, kept

    def _riser_cut(self, box: OrientedBox, cloud: FloatArray) -> tuple[OrientedBox, FloatArray]:
        """:func:`riser_bounded`, shedding the model points past the cut."""
        bounded = riser_bounded(box, self._stairs())
        if bounded is box:
            return box, cloud
        kept = _shed(bounded, cloud)
        log.info(
            "box %s reached past the riser behind its tread: cut to %s, %d model points shed",
            np.round(box.size, 2).tolist(),
            np.round(bounded.size, 2).tolist(),
            len(cloud) - len(kept),
        )
        return bounded, kept

    def _visual_update(
        self, obj: TrackedObject, t: _Track, target: OrientedBox, det: Detection, how: str, stamp_s: float, rep: _Report
    ) -> None:
        t.missed, t.reported = 0, False
        if t.push is not None:  # the foot is on it: proprioception is authoritative until it ends
            rep.matched.append((obj.id, "during_push"))
            return
        view = det.box
        det = self._depth_bounded(t, self._height_bounded(obj, t, det), target)
        seed = target.center - obj.box.center
        merge = merge_cloud(obj.cloud, det.points, seed, self.cfg)
        if merge.accepted:
            # the merged cloud adds faces seen before; perception's box of this view may be
            # completed beyond its points (a face-only view): keep both extents
            merged, _, _ = stair_aligned_box(
                merge.cloud, self._stairs(), self.world.ground_z, yaw=det.box.yaw, extent_pct=MERGED_EXTENT_PCT
            )
            box, cloud = self._footprint_bounded(t, union_box(merged, det.box), det.box, merge.cloud)
            merge = replace(merge, cloud=cloud)
        else:
            rep.rejected.append(obj.id)
            if t.pending is None and _fragment(det.box, obj.box):
                # a sliver ICP cannot place (at the image border, half hidden by a leg) says the
                # object is there but not where its faces are: the model stays as it was
                log.debug(
                    "object %d: partial view %s of %s kept out of its model",
                    obj.id,
                    np.round(det.box.size, 2).tolist(),
                    np.round(obj.box.size, 2).tolist(),
                )
                self.world.update_object(obj.id, "partial_view", last_seen_s=stamp_s)
                rep.matched.append((obj.id, "partial"))
                return
            box = det.box
        box, cloud = self._riser_cut(box, merge.cloud)
        merge = replace(merge, cloud=cloud)
        extra = dict(obj.extra, icp_fitness=merge.fitness, icp_rmse_m=merge.rmse_m)
        if t.pending is not None:
            err = float(np.linalg.norm(box.center - t.pending.box().center))
            self.prediction_errors.setdefault(obj.id, []).append(err)
            rep.errors.append((obj.id, err))
            extra.update(prediction_error_m=err, push_fraction_predicted=t.pending.fraction)
            log.info("object %d re-detected (%s) %.3f m from its %s prediction", obj.id, how, err, self.predictor.name)
        t.filter.update(self._xy(box.center))
        status, reason = ObjectStatus.VISIBLE, ""
        if self._beyond_edge(box):
            status, reason = ObjectStatus.OFF_STAIRCASE, "re-detected beyond the tread's open edge"
            if obj.status is not ObjectStatus.OFF_STAIRCASE:
                rep.off.append((obj.id, reason))
        self.world.update_object(
            obj.id,
            "visual_update",
            box=box,
            cloud=merge.cloud,
            status=status,
            status_reason=reason,
            predicted_box=None,
            last_seen_s=stamp_s,
            extra=extra,
        )
        prims = self._primitives_for(obj, box, view, det)
        if prims and obj.movability is not Movability.STATIC:
            self.world.set_primitives(obj.id, prims)
        t.pending, t.reobserve = None, None
        t.visual_updates += 1
        rep.matched.append((obj.id, how))

    def _primitives_for(
        self, obj: TrackedObject, box: OrientedBox, view: OrientedBox, det: Detection
    ) -> tuple[MovablePrimitive, ...]:
        """The primitives of the object's new model box. Perception traced the view's: when the
        model's box differs from it (faces merged from earlier views, a height cut), they are
        traced again from the model's box, else a primitive of a half-seen sliver would place the
        push face inside the object and count its missing width as distance already pushed."""
        s = self._stairs()
        if self._trace is None or s is None or not (det.primitives or obj.primitives):
            return det.primitives
        if det.primitives and _same_box(box, view):
            return det.primitives
        step = s.tread_index_at(float(s.to_stair(box.center)[0, 0]))
        others = [
            o.predicted_box or o.box
            for o in self.world.objects()
            if o.id != obj.id and o.status is not ObjectStatus.OFF_STAIRCASE
        ]
        return self._trace(box, s, step, others, self._sensor_xyz)

    def _height_bounded(self, obj: TrackedObject, t: _Track, det: Detection) -> Detection:
        """Before any push, a view sets how tall the object is; after one, a view taller than that
        (by HEIGHT_GROWTH_TOL_M) is cut to it: its points above are foreign structure (a wall,
        an object behind) that joined the cluster, and kept in the model they would stay for good."""
        h = float(det.box.size[2])
        if not t.pushed:
            t.height_m = max(t.height_m or 0.0, h)
            return det
        if t.height_m is None or h <= t.height_m + HEIGHT_GROWTH_TOL_M:
            return det
        keep = det.points[:, 2] <= det.box.bottom_z + t.height_m + HEIGHT_GROWTH_TOL_M
        if int(keep.sum()) < MIN_BOUNDED_POINTS:
            return det
        pts = det.points[keep]
        # the footprint from the points that stay; the bottom is the view's (its support), the
        # top at most the known height above it
        fit, _, _ = stair_aligned_box(pts, self._stairs(), self.world.ground_z, yaw=det.box.yaw)
        bottom = det.box.bottom_z
        height = min(fit.top_z - bottom, t.height_m + HEIGHT_GROWTH_TOL_M)
        center = np.array([fit.center[0], fit.center[1], bottom + height / 2])
        box = OrientedBox(center, np.array([fit.size[0], fit.size[1], height]), det.box.yaw)
        log.info(
            "object %d: view %.2f m tall cut to its %.2f m (%d foreign points above it shed)",
            obj.id,
            h,
            t.height_m,
            len(keep) - len(pts),
        )
        return replace(det, box=box, points=pts)

    def _depth_bounded(self, t: _Track, det: Detection, model: OrientedBox | None = None) -> Detection:
        """A view whose top the camera could not see has a guessed depth (perception completes it
        up to the lateral size); once a view that saw the top showed how deep the object is, the
        guess gives way to it: the completed back is cut to that depth (never into the view's own
        points). Otherwise the model box, a union with every view, keeps the guess, and views that
        alternate between seeing the top and not make it jump by the difference.
        Without a measured depth, a guess is laid behind the front face of the object's ``model``
        box, not the view's: a view of a hollow frame's far bars alone (its front bars hidden by
        the tread nose) looks like a front face 20 cm deeper, and its guess grew the frame's model
        from 0.28 to 0.55 m along the stairs (development seeds, gen-100-0025)."""
        s = self._stairs()
        if s is None or len(det.points) == 0:
            return det
        shown, top_seen = seen_depth(det.points, s)
        view = float(det.box.size[0])
        if view <= shown + COMPLETED_DEPTH_TOL_M:  # not completed: the view measured its depth
            if top_seen:
                t.depth_m = max(t.depth_m or 0.0, view)
            return det
        if t.depth_m is not None:
            depth = max(shown, t.depth_m)
        elif model is not None:
            front = float(_rect(det.box, s)[0])
            depth = max(shown, float(_rect(model, s)[0]) + view - front)
        else:
            return det
        if view <= depth + COMPLETED_DEPTH_TOL_M:
            return det
        axis = np.array([np.cos(det.box.yaw), np.sin(det.box.yaw), 0.0])  # completion extends +x
        center = det.box.center + axis * (depth - view) / 2  # the front face stays
        size = np.array([depth, det.box.size[1], det.box.size[2]])
        log.debug("object view: completed depth %.2f m cut to %.2f m", view, depth)
        return replace(det, box=OrientedBox(center, size, det.box.yaw))

    def _new_object(self, det: Detection, stamp_s: float, rep: _Report) -> None:
        for oid, t in self._tracks.items():
            if t.push is not None and oid in self.world:
                pred = t.push.box()
                if pred.contains(det.box.center[None, :], margin_m=PUSHED_OBJECT_MARGIN_M)[0]:
                    log.debug("cluster next to object %d under push ignored", oid)
                    return
        det_rect = _rect(det.box, self._stairs())
        if max(det_rect[2] - det_rect[0], det_rect[3] - det_rect[1]) < MIN_NEW_OBJECT_M:
            log.debug("cluster %s too small for an object: not created", np.round(det.box.size, 2).tolist())
            return
        for obj in self.world.objects():
            # a piece of an object its detection left out (DBSCAN split a face off at a gap in
            # the cloud): its centre lies in the object's box, and it is the smaller of the two;
            # or a cluster that overlaps the object's footprint (objects never interpenetrate:
            # a hollow frame seen as its near bars and as its far bars with the riser behind)
            box = obj.predicted_box or obj.box
            inside = _fragment(det.box, box) and box.contains(det.box.center[None, :], margin_m=FRAGMENT_MARGIN_M)[0]
            if inside or _cover(det_rect, _rect(box, self._stairs())) >= PIECE_COVER:
                log.debug("cluster inside object %d taken for a piece of it", obj.id)
                return
        s = self._stairs()
        step = None
        if s is not None:
            step = s.tread_index_at(float(s.to_stair(det.box.center)[0, 0]))
        box, cloud = self._riser_cut(det.box, voxel_cap(det.points, self.cfg.cloud_voxel_m, self.cfg.cloud_max_points))
        mov = Movability.STATIC if det.static else Movability.POTENTIALLY_MOVABLE
        obj = self.world.add_object(
            box,
            cloud,
            stamp_s,
            mov,
            staircase_id=s.id if s else None,
            step_index=step,
            reason=det.reason or "new cluster",
        )
        if det.primitives and not det.static:
            obj = self.world.set_primitives(obj.id, det.primitives)
        t = self._track(obj)
        t.height_m = float(det.box.size[2])
        self._depth_bounded(t, det)  # a first view that saw the top sets the depth
        rep.created.append(obj.id)

    def _missed(
        self, obj: TrackedObject, t: _Track, target: OrientedBox, sensor_pose: FloatArray | None, rep: _Report
    ) -> None:
        if t.push is not None or obj.status is ObjectStatus.OFF_STAIRCASE:
            return  # occluded by the pushing leg (expected), or already decided
        in_view = True
        if self.camera is not None and sensor_pose is not None:
            in_view = self.camera.box_visible(target, sensor_pose)
        if not in_view:
            t.missed = 0
            if t.pending is not None and t.reobserve is None:
                self._request_reobservation(obj, t, target, sensor_pose, rep)
            return
        t.missed += 1
        if t.missed < self.cfg.lost_after_frames or t.reported:
            return
        t.reported = True
        n = self.cfg.lost_after_frames
        if not t.pushed and t.visual_updates + 1 < self.cfg.confirm_frames:
            reason = f"seen in {t.visual_updates + 1} frame(s), then not in {n} frames in view: a phantom"
            self.world.remove_object(obj.id, reason)
            del self._tracks[obj.id]
            rep.lost.append((obj.id, reason))
            return
        if t.pending is not None and (t.pending.at_open_edge(self.cfg.edge_tolerance_m) or self._beyond_edge(target)):
            reason = (
                f"pushed {t.pending.distance_m:.2f} m along a {t.pending.primitive.length_m:.2f} m "
                f"primitive ending at an open edge and not re-detected for {n} frames"
            )
            self.world.update_object(obj.id, "off_staircase", status=ObjectStatus.OFF_STAIRCASE, status_reason=reason)
            t.pending = None
            rep.off.append((obj.id, reason))
        else:
            reason = f"expected in view but not detected for {n} frames"
            self.world.set_status(obj.id, ObjectStatus.LOST, reason)
            rep.lost.append((obj.id, reason))
        log.warning("object %d: %s", obj.id, reason)

    def _request_reobservation(
        self, obj: TrackedObject, t: _Track, target: OrientedBox, sensor_pose: FloatArray | None, rep: _Report
    ) -> None:
        reason = "predicted outside the camera's field of view after a push"
        if obj.status is not ObjectStatus.PREDICTED or obj.status_reason != reason:
            self.world.set_status(obj.id, ObjectStatus.PREDICTED, reason)
        if self.camera is None or sensor_pose is None:
            return
        pose = reobservation_pose(
            target,
            self.camera,
            sensor_pose,
            self.cfg.reobserve_standoff_m,
            self.cfg.reobserve_bearings_deg,
            self._stairs(),
        )
        if pose is None:
            log.warning("object %d: no re-observation pose sees its predicted box", obj.id)
            return
        t.reobserve = ReobservationRequest(obj.id, *pose, reason=reason)
        rep.reobserve.append(t.reobserve)
        log.info("object %d out of view; re-observe from (%.2f, %.2f, %.2f)", obj.id, *pose)

    # ------------------------------------------------------------------ executor signals
    @_locked
    def begin_push(self, object_id: int, primitive: MovablePrimitive) -> None:
        obj = self.world.get(object_id)
        if obj.movability is Movability.STATIC:
            raise ValueError(f"object {object_id} is static ({obj.movability_reason}); no push")
        t = self._track(obj)
        if not t.pushed:
            t.footprint_m = np.array((obj.predicted_box or obj.box).size[:2], dtype=np.float64)
        t.pushed = True
        t.push = self.predictor.begin(obj.predicted_box or obj.box, primitive)
        t.pending, t.reobserve, t.missed = None, None, 0
        self.world.update_object(
            object_id,
            "push_begin",
            predicted_box=t.push.box(),
            status=ObjectStatus.PREDICTED,
            status_reason="push in progress",
        )

    @_locked
    def contact(self, object_id: int, foot_position: npt.ArrayLike) -> None:
        """The pushing foot is in contact at ``foot_position`` (odom): move the predicted box."""
        t = self._active(object_id)
        old = t.push
        assert old is not None
        t.push = self.predictor.contact(old, foot_position)
        delta = t.push.distance_m - old.distance_m
        box = t.push.box()
        if delta > 0:
            t.filter.predict(self._dxy(old.primitive.direction_vec * delta), sigma_m=0.0)
            self.world.update_object(object_id, "predicted", predicted_box=box)

    @_locked
    def end_push(self, object_id: int) -> None:
        """Contact phase over; the prediction (world model ``predicted_box``) holds until vision
        confirms or corrects it."""
        t = self._active(object_id)
        old = t.push
        assert old is not None
        state = self.predictor.end(old)
        delta = state.distance_m - old.distance_m
        blind = self.predictor.name == "open_loop" or not state.contact_seen
        t.filter.predict(self._dxy(state.primitive.direction_vec * delta), sigma_m=0.0)
        t.filter.push_noise(state.distance_m - state.start_m, self.cfg.filter_open_loop_sigma_m if blind else 0.0)
        t.push, t.pending = None, state
        box = state.box()
        self.world.update_object(
            object_id,
            "push_end",
            predicted_box=box,
            status=ObjectStatus.PREDICTED,
            status_reason="awaiting visual confirmation after push",
            extra=dict(self.world.get(object_id).extra, push_fraction_predicted=state.fraction),
        )
        log.info(
            "object %d push ended: predicted %.3f m of %.3f m (%s)",
            object_id,
            state.distance_m,
            state.primitive.length_m,
            self.predictor.name,
        )

    @_locked
    def mark_static(self, object_id: int, reason: str) -> None:
        """Stalled push or too heavy: static from now on (an active push is closed as is)."""
        t = self._track(self.world.get(object_id))
        if t.push is not None:
            t.pending = replace(t.push, in_contact=False, ended=True)
            t.push = None
            self.world.update_object(object_id, "push_end", predicted_box=t.pending.box())
        self.world.set_movability(object_id, Movability.STATIC, reason)

    def _active(self, object_id: int) -> _Track:
        t = self._track(self.world.get(object_id))
        if t.push is None:
            raise ValueError(f"object {object_id} has no push in progress (call begin_push first)")
        return t
