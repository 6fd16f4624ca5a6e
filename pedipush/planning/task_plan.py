"""Task plan: which objects to push, in which direction, and in what order (beyond the paper).

The method leaves task-plan generation out of scope. This planner clears a climbing corridor:
a lateral band of the staircase (robot width + margin) that the robot walks up. Every push runs
to its primitive's end, so the plan chooses, for all movable objects together, which to leave
and which way to push the others: the choice whose end boxes (and the static objects) leave the
widest corridor up to the planned width, then the one with the fewest pushes, then the shortest
total push, then the corridor nearest the stair centre line. Pushing each object the shorter way
out of a central corridor can leave no corridor at all where both ways to one wall would (two
objects on different treads of a walled staircase, pushed to opposite walls). Tasks run lowest
tread first.
"""

from __future__ import annotations

import itertools
import logging
from dataclasses import dataclass

import numpy as np

from pedipush.world.geometry import OrientedBox
from pedipush.world.model import WorldModel
from pedipush.world.objects import Movability, ObjectStatus, PushDirection, TrackedObject
from pedipush.world.staircase import Staircase

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PushTask:
    """Push ``object_id`` along its ``direction`` primitive by at least ``clear_distance_m``."""

    object_id: int
    direction: PushDirection
    clear_distance_m: float
    reason: str = ""
    explicit: bool = False  # given by the user (``--plan``): the executor keeps its direction


@dataclass(frozen=True)
class TaskPlan:
    tasks: tuple[PushTask, ...]
    corridor_center_y_m: float  # stair frame
    corridor_width_m: float
    blocked_reason: str = ""  # non-empty: the stairs cannot be cleared

    @property
    def feasible(self) -> bool:
        return not self.blocked_reason


class PlanError(ValueError):
    """An explicit plan names an unknown object or a primitive it does not have."""


#: a primitive shorter than this (m) is no push option
MIN_PUSH_M = 0.01


def _lateral_span(stairs: Staircase, box: OrientedBox) -> tuple[float, float]:
    y = stairs.to_stair(np.column_stack([box.footprint(), np.zeros(4)]))[:, 1]
    return float(y.min()), float(y.max())


def _in_corridor(span: tuple[float, float], center: float, half: float) -> bool:
    return span[1] > center - half and span[0] < center + half


def free_gaps(lo: float, hi: float, spans: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """The intervals of [``lo``, ``hi``] that no span (a, b) covers, in order."""
    gaps, edge = [], lo
    for a, b in sorted(spans):
        if min(a, hi) > edge:
            gaps.append((edge, min(a, hi)))
        edge = max(edge, b)
    if edge < hi:
        gaps.append((edge, hi))
    return gaps


def widest_corridor(
    stairs: Staircase,
    spans: list[tuple[float, float]],
    prefer_y_m: float,
    max_width_m: float,
    min_width_m: float = 0.0,
) -> tuple[float, float] | None:
    """(centre, width) of the widest corridor up the treads (at most ``max_width_m``) that no
    lateral span (stair y) intrudes into, its centre nearest ``prefer_y_m``; None when it is
    narrower than ``min_width_m``."""
    lo, hi = stairs.y_center_m - stairs.width_m / 2, stairs.y_center_m + stairs.width_m / 2
    best: tuple[float, float] | None = None
    for a, b in free_gaps(lo, hi, spans):
        width = min(b - a, max_width_m)
        center = float(np.clip(prefer_y_m, a + width / 2, b - width / 2))
        key = (round(width, 3), -abs(center - prefer_y_m))
        if width > 0 and (best is None or key > (round(best[1], 3), -abs(best[0] - prefer_y_m))):
            best = (center, width)
    return best if best is not None and best[1] >= min_width_m - 1e-9 else None


@dataclass(frozen=True)
class _Choice:
    """One assignment of the movable objects: pushed (direction) or left (None), and its corridor."""

    directions: tuple[PushDirection | None, ...]
    corridor: tuple[float, float] | None
    pushes: int
    push_m: float

    def score(self, stairs: Staircase) -> tuple[float, int, float, float]:
        width = -1.0 if self.corridor is None else round(self.corridor[1], 3)
        off_centre = 0.0 if self.corridor is None else abs(self.corridor[0] - stairs.y_center_m)
        return (width, -self.pushes, -round(self.push_m, 3), -off_centre)


def _choose_pushes(
    stairs: Staircase, statics: list[TrackedObject], movable: list[TrackedObject], width: float
) -> _Choice:
    """The best assignment of the movable objects (see the module docstring)."""
    fixed = [_lateral_span(stairs, o.box) for o in statics]
    options: list[list[tuple[PushDirection | None, tuple[float, float], float]]] = []
    for obj in movable:
        opts: list[tuple[PushDirection | None, tuple[float, float], float]] = [
            (None, _lateral_span(stairs, obj.box), 0.0)
        ]
        for d in (PushDirection.LEFT, PushDirection.RIGHT):
            prim = obj.primitive(d)
            if prim is not None and prim.length_m > MIN_PUSH_M:
                opts.append((d, _lateral_span(stairs, prim.end_box), prim.length_m))
        options.append(opts)
    best: _Choice | None = None
    for combo in itertools.product(*options):
        corridor = widest_corridor(stairs, fixed + [span for _, span, _ in combo], stairs.y_center_m, width)
        pushed = [length for d, _, length in combo if d is not None]
        choice = _Choice(tuple(d for d, _, _ in combo), corridor, len(pushed), float(sum(pushed)))
        if best is None or choice.score(stairs) > best.score(stairs):
            best = choice
    assert best is not None
    return best


def plan_tasks(
    world: WorldModel, robot_width_m: float = 0.5, margin_m: float = 0.1, min_margin_m: float = 0.03
) -> TaskPlan:
    """Plan pushes that clear a climbing corridor on the first staircase of ``world``.

    Blocked when the static objects leave no corridor of robot width + 2 ``margin_m``; else the
    pushes are chosen as the module docstring says (the climb corridor is chosen again from where
    the objects really lie once the pushes are done: :func:`climb_corridor`).
    """
    stairs = world.staircase()
    width = robot_width_m + 2 * margin_m
    if stairs is None:
        return TaskPlan((), 0.0, width, blocked_reason="no staircase in the world model")
    active = [o for o in world.objects() if o.status not in (ObjectStatus.OFF_STAIRCASE, ObjectStatus.LOST)]
    statics = [o for o in active if o.movability is Movability.STATIC]
    movable = [o for o in active if o.movability is not Movability.STATIC]
    if (
        widest_corridor(stairs, [_lateral_span(stairs, o.box) for o in statics], stairs.y_center_m, width, width)
        is None
    ):
        ids = ", ".join(str(o.id) for o in statics) or "none"
        return TaskPlan(
            (),
            stairs.y_center_m,
            width,
            blocked_reason=(
                f"no {width:.2f} m corridor up the {stairs.width_m:.2f} m wide staircase avoids the "
                f"static objects (ids {ids})"
            ),
        )
    choice = _choose_pushes(stairs, statics, movable, width)
    clears = choice.corridor is not None and choice.corridor[1] >= robot_width_m + 2 * min_margin_m - 1e-9
    center, width = choice.corridor or (stairs.y_center_m, width)
    half = width / 2
    tasks: list[tuple[int, float, PushTask]] = []
    for obj, d in zip(movable, choice.directions, strict=True):
        if d is None:
            continue
        lo, hi = _lateral_span(stairs, obj.box)
        need = (center + half) - lo if d is PushDirection.LEFT else hi - (center - half)
        reason = (
            f"clears the corridor after {need:.2f} m"
            if clears
            else "no choice of pushes clears a corridor for the robot; pushing as far as possible"
        )
        step = obj.step_index if obj.step_index is not None else 0
        tasks.append((step, float(obj.box.center[2]), PushTask(obj.id, d, max(float(need), 0.0), reason=reason)))
    tasks.sort(key=lambda t: (t[0], t[1]))
    plan = TaskPlan(tuple(t for _, _, t in tasks), center, width)
    log.info(
        "task plan: corridor y=%.2f (%.2f m wide), %d task(s): %s",
        center,
        width,
        len(plan.tasks),
        ", ".join(f"#{t.object_id}→{t.direction.value}" for t in plan.tasks) or "none",
    )
    return plan


def climb_corridor(
    world: WorldModel,
    prefer_y_m: float,
    max_width_m: float = 0.7,
    robot_width_m: float = 0.5,
    min_margin_m: float = 0.03,
) -> tuple[float, float] | None:
    """(centre, width) in the stair frame of the widest free corridor (up to ``max_width_m``) up the
    stairs as the world model has them now (after the pushes), closest to ``prefer_y_m``; None when
    no corridor of ``robot_width_m`` + 2·``min_margin_m`` passes the objects still on the treads.

    A lost object counts where it was last seen: it was lost on the stairs (after a push, often
    pressed against a wall) and nothing says it left them; only objects known to be off the
    staircase are ignored."""
    stairs = world.staircase()
    if stairs is None:
        return None
    on_stairs = [o for o in world.objects() if o.status is not ObjectStatus.OFF_STAIRCASE]
    spans = [_lateral_span(stairs, o.box) for o in on_stairs]
    width = max(max_width_m, robot_width_m + 2 * min_margin_m)
    return widest_corridor(stairs, spans, prefer_y_m, width, robot_width_m + 2 * min_margin_m)


def parse_plan_spec(spec: str) -> list[tuple[int, PushDirection]]:
    """Syntax of an explicit plan "ID:left,ID:right" (checkable before anything moves)."""
    entries = []
    for part in (p.strip() for p in spec.split(",") if p.strip()):
        try:
            sid, sdir = part.split(":")
            entries.append((int(sid), PushDirection(sdir.strip().lower())))
        except ValueError:
            raise PlanError(f"plan entry {part!r}: expected ID:left or ID:right") from None
    if not entries:
        raise PlanError(f"empty plan {spec!r}: expected ID:left or ID:right, comma-separated")
    return entries


def explicit_plan(world: WorldModel, spec: str) -> TaskPlan:
    """An explicit plan (``--plan``) checked against the world model; a wrong id or a missing
    primitive makes the plan infeasible with the reason (ids exist only once perception ran)."""
    tasks = []
    stairs = world.staircase()
    center = stairs.y_center_m if stairs else 0.0
    for oid, direction in parse_plan_spec(spec):
        entry = f"{oid}:{direction.value}"
        if oid not in world:
            known = ", ".join(str(o.id) for o in world.objects()) or "none"
            return TaskPlan(
                (), center, 0.0, blocked_reason=f"plan entry {entry!r}: no object with id {oid} (tracked ids: {known})"
            )
        prim = world.get(oid).primitive(direction)
        if prim is None:
            return TaskPlan(
                (), center, 0.0, blocked_reason=f"plan entry {entry!r}: object {oid} has no {direction.value} primitive"
            )
        tasks.append(PushTask(oid, direction, prim.length_m, reason="explicit plan", explicit=True))
    return TaskPlan(tuple(tasks), center, 0.0)
