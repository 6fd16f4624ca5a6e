"""Per-object outcomes against ground truth (the success rules of shared/SCENES.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from pedipush.world.geometry import FloatArray, OrientedBox
from pedipush.world.model import WorldModel
from pedipush.world.objects import Movability, ObjectStatus
from pedipush.world.staircase import Staircase

#: an object that moved less than this (m) and turned less than this (rad) was not touched
UNTOUCHED_M = 0.01
UNTOUCHED_YAW_RAD = math.radians(2.0)


@dataclass(frozen=True)
class TrueObject:
    """An object's true state in the world frame (what the simulator knows)."""

    index: int
    kind: str
    mass_kg: float
    box: OrientedBox  # current true pose, bounding box of the shape
    step: int
    expected: str  # "cleared" | "marked_static"
    start_center: FloatArray | None = None  # world, where the trial started it
    start_yaw: float | None = None

    def untouched(self) -> bool:
        """Still where the trial started it (within UNTOUCHED_M and UNTOUCHED_YAW_RAD): nothing
        pushed or brushed it (a touch that moves an object less than this is not told apart)."""
        if self.start_center is None or self.start_yaw is None:
            return False
        moved = float(np.linalg.norm(self.box.center[:2] - np.asarray(self.start_center)[:2]))
        turned = abs(math.remainder(self.box.yaw - self.start_yaw, math.pi / 2))  # box symmetry
        return moved < UNTOUCHED_M and turned < UNTOUCHED_YAW_RAD


class GroundTruth(Protocol):
    """What evaluation needs from a simulator (provided by the sim backend)."""

    def true_objects(self) -> list[TrueObject]: ...
    def true_staircase(self) -> Staircase: ...
    def odom_T_world(self) -> FloatArray: ...


@dataclass(frozen=True)
class Tolerances:
    edge_m: float = 0.05
    tracking_m: float = 0.10


def to_world(odom_T_world: FloatArray, p_odom: FloatArray) -> FloatArray:
    world_T_odom = np.linalg.inv(odom_T_world)
    return np.asarray(world_T_odom[:3, :3] @ p_odom + world_T_odom[:3, 3])


def at_edge_or_off(stairs: Staircase, box: OrientedBox, tol_m: float) -> tuple[bool, bool]:
    """(at the lateral edge or wall within ``tol_m``, off the staircase) for a true box."""
    local = stairs.to_stair(box.corners())
    center = stairs.to_stair(box.center)[0]
    half = stairs.width_m / 2
    y_lo, y_hi = float(local[:, 1].min()), float(local[:, 1].max())
    step = stairs.tread_index_at(float(center[0]))
    on_tread_z = stairs.tread_height(step) if step > 0 else stairs.origin[2]
    off = abs(center[1] - stairs.y_center_m) > half or box.bottom_z < on_tread_z - 0.05
    at_edge = (y_hi >= stairs.y_center_m + half - tol_m) or (y_lo <= stairs.y_center_m - half + tol_m)
    return at_edge, off


def match_initial(
    world: WorldModel, truth: list[TrueObject], odom_T_world: FloatArray, max_dist_m: float = 0.25
) -> dict[int, int]:
    """Scene index → the tracked id whose first box is nearest its true centre (greedy)."""
    pairs = []
    for obj in world.objects():
        c = to_world(odom_T_world, obj.box.center)
        for t in truth:
            d = float(np.linalg.norm(c[:2] - t.box.center[:2]))
            if d <= max_dist_m:
                pairs.append((d, t.index, obj.id))
    out: dict[int, int] = {}
    used: set[int] = set()
    for _, idx, oid in sorted(pairs):
        if idx not in out and oid not in used:
            out[idx] = oid
            used.add(oid)
    return out


def object_outcome(
    t: TrueObject,
    stairs: Staircase,
    world: WorldModel,
    tracked_id: int | None,
    odom_T_world: FloatArray,
    tol: Tolerances,
) -> dict[str, Any]:
    """Outcome of one scene object at the end of a run (keys of results.json's objects)."""
    at_edge, off = at_edge_or_off(stairs, t.box, tol.edge_m)
    tracked = world.get(tracked_id) if tracked_id is not None and tracked_id in world else None
    tracked_center = None
    err = math.nan
    if tracked is not None:
        tracked_center = to_world(odom_T_world, (tracked.predicted_box or tracked.box).center)
        err = float(np.linalg.norm(tracked_center - t.box.center))
    identity = tracked is not None and (err <= tol.tracking_m or (off and tracked.status is ObjectStatus.OFF_STAIRCASE))
    if tracked is None:
        outcome = "skipped"
    elif tracked.movability is Movability.STATIC:
        outcome = "marked_static"
    elif tracked.status is ObjectStatus.LOST or not identity:
        outcome = "lost"
    elif at_edge or off:
        outcome = "cleared"
    else:
        outcome = "not_cleared"
    return {
        "index": t.index,
        "kind": t.kind,
        "mass_kg": round(t.mass_kg, 3),
        "outcome": outcome,
        "expected": t.expected,
        "success": outcome == t.expected,
        "final_true_center": [round(float(v), 4) for v in t.box.center],
        "final_tracked_center": None if tracked_center is None else [round(float(v), 4) for v in tracked_center],
        "final_tracking_error_m": None if math.isnan(err) else round(err, 4),
        "identity_kept": bool(identity),
        "tracked_id": tracked_id,
    }
