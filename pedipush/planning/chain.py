"""Chain pushes: neighbours pressed against an object's far face are pushed off the staircase with it.

Two objects side by side on a tread with less than a foot's room between them cannot be pushed
apart: each one's push face is the gap. Pushed from its free face instead, an object carries the
neighbours in front of it along the tread; on an open side they fall off first and the object
goes on to the edge. The pushed object's primitive ignores the carried ones; each carried object
gets its own primitive to the edge, and the tracker moves it once the pushed object has closed
the gap (its leading face is the carried object's "foot").
"""

from __future__ import annotations

import numpy as np

from pedipush.planning.executor_ports import Carried, ChainPush
from pedipush.planning.foot_path import PlanningWorld
from pedipush.planning.foot_path_worlds import straight_primitive
from pedipush.world import OrientedBox, PrimitiveEnd, PushDirection, Staircase, WorldModel
from pedipush.world.objects import Movability, ObjectStatus

#: a neighbour nearer than this (m) in front of the pushed object's far face leaves no room for the
#: foot behind it (foot sphere Ø 7.2 cm + the planner's margin both sides): it is carried along
CHAIN_GAP_M = 0.10
#: boxes overlapping along the stairs by less than this (m) are not in each other's lane
LANE_OVERLAP_M = 0.02
#: a chain push shorter than this (m) is no push
MIN_CHAIN_PUSH_M = 0.05


def _span(stairs: Staircase, box: OrientedBox) -> tuple[float, float, float, float]:
    """(x_lo, x_hi, y_lo, y_hi) of the box's footprint in the stair frame."""
    p = stairs.to_stair(np.column_stack([box.footprint(), np.zeros(4)]))
    return float(p[:, 0].min()), float(p[:, 0].max()), float(p[:, 1].min()), float(p[:, 1].max())


def _extent(box: OrientedBox, u: np.ndarray) -> float:
    """The box's footprint length along the unit vector ``u`` (2,)."""
    proj = (box.footprint() - box.center[:2]) @ u
    return float(proj.max() - proj.min())


def _in_front(stairs: Staircase, a: OrientedBox, b: OrientedBox, sign: float) -> float | None:
    """Gap (m) from ``a``'s face towards stair ``sign``·y to ``b``, when ``b`` is in ``a``'s lane there."""
    ax0, ax1, ay0, ay1 = _span(stairs, a)
    bx0, bx1, by0, by1 = _span(stairs, b)
    if min(ax1, bx1) - max(ax0, bx0) < LANE_OVERLAP_M:
        return None
    gap = by0 - ay1 if sign > 0 else ay0 - by1
    return gap if gap > -CHAIN_GAP_M else None  # b behind a (or overlapping it far) is not in front


def chain_push(world: WorldModel, object_id: int) -> ChainPush | None:
    """The shortest push of ``object_id`` towards an open side that carries the movable neighbours
    in front of it (each within CHAIN_GAP_M of the one before) off that side; None when there are
    no such neighbours, the side is walled, or something else stops the chain short of the edge."""
    stairs = world.staircase()
    if stairs is None or object_id not in world:
        return None
    target = world.get(object_id)
    step = target.step_index
    if step is None or step < 1:
        return None
    # a lost object counts where it was last seen (two objects this close often merge into one
    # cluster, and one of them goes unseen for a while)
    others = {o.id: o for o in world.objects() if o.id != object_id and o.status is not ObjectStatus.OFF_STAIRCASE}
    best: ChainPush | None = None
    for direction, sign in ((PushDirection.LEFT, 1.0), (PushDirection.RIGHT, -1.0)):
        if stairs.wall_left if sign > 0 else stairs.wall_right:
            continue  # carried objects would end pressed against the wall, the pushed one short of it
        chain: list[int] = []
        front = target.box
        while True:
            nxt = [
                (g, oid)
                for oid, o in others.items()
                if oid not in chain
                and o.step_index == step
                and (g := _in_front(stairs, front, o.box, sign)) is not None
                and g < CHAIN_GAP_M
            ]
            if not nxt:
                break
            _, oid = min(nxt)
            chain.append(oid)
            front = others[oid].box
        if not chain or any(others[c].movability is Movability.STATIC for c in chain):
            continue
        rest = {i: o.box for i, o in others.items() if i not in chain}
        pw = PlanningWorld(stairs, {object_id: target.box, **rest})
        prim = straight_primitive(pw, object_id, direction, step)
        if prim.end_reason is not PrimitiveEnd.EDGE or prim.length_m < MIN_CHAIN_PUSH_M:
            continue
        u = prim.direction_vec[:2]
        carried = []
        lead = _extent(target.box, u)
        for c in chain:
            own = straight_primitive(PlanningWorld(stairs, {c: others[c].box, **rest}), c, direction, step)
            if own.end_reason is not PrimitiveEnd.EDGE:
                break
            carried.append(Carried(c, own, lead))
            lead += _extent(others[c].box, u)  # the next one is pushed by this one's far face
        if len(carried) < len(chain):
            continue
        if best is None or prim.length_m < best.primitive.length_m:
            best = ChainPush(direction, prim, tuple(carried))
    return best


__all__ = ["CHAIN_GAP_M", "chain_push"]
