"""Movable primitives: push left / right along the step by small box translations (the method)."""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence

import numpy as np

from pedipush.perception.settings import PerceptionConfig
from pedipush.world.geometry import FloatArray, OrientedBox, rot2
from pedipush.world.objects import MovablePrimitive, PrimitiveEnd, PushDirection
from pedipush.world.staircase import Staircase

log = logging.getLogger(__name__)
EPS = 1e-3  # overlaps below 1 mm are contact, not collision


def _stair_rect(box: OrientedBox, stair: Staircase) -> tuple[float, float, float, float]:
    """(cx, cy, half_along, half_lateral) of a box in the stair frame (box yaw ≈ stair yaw)."""
    c = (box.center[:2] - stair.origin[:2]) @ rot2(stair.yaw)
    dy = box.yaw - stair.yaw
    ca, sa = abs(math.cos(dy)), abs(math.sin(dy))
    a, b = box.size[0] / 2, box.size[1] / 2
    return float(c[0]), float(c[1]), a * ca + b * sa, a * sa + b * ca


def movable_primitives(
    box: OrientedBox, stair: Staircase, step_index: int, others: Sequence[OrientedBox], cfg: PerceptionConfig
) -> tuple[MovablePrimitive, ...]:
    """Push-left and push-right primitives of ``box`` resting on tread ``step_index``.

    The path starts at the box's pose and is traced by translations of ``primitive_step_m``
    along stair ±y. It ends at the last pose before (1) the box would intersect a wall or
    another object grown by ``primitive_clearance_m`` (stair structure it already touches does
    not count) or (2) a bottom vertex
    would leave the navigable surface (the tread's lateral extent; the ground off the stair).
    The contact point is the centre of the face farthest from the motion.
    """
    cx, cy, ha, hb = _stair_rect(box, stair)
    k = step_index
    y_lo, y_hi = stair.lateral_extent(max(k, 1))
    y_lo, y_hi = y_lo - stair.y_center_m, y_hi - stair.y_center_m
    cy -= stair.y_center_m
    n = math.ceil(cfg.primitive_max_length_m / cfg.primitive_step_m)
    d = np.arange(1, n + 1) * cfg.primitive_step_m
    rects = []
    for o in others:
        ox, oy, oa, ob = _stair_rect(o, stair)
        oy -= stair.y_center_m
        if o.top_z <= box.bottom_z + EPS or o.bottom_z >= box.top_z - EPS:
            continue  # no height overlap: the box passes over/under it
        if abs(ox - cx) >= oa + ha - EPS:
            continue  # not in the box's lane along the step
        ob_grown = ob + cfg.primitive_clearance_m
        if abs(oy - cy) < ob_grown + hb - EPS:
            ob_grown = abs(oy - cy) - hb  # closer than the clearance already: only no overlap
            if ob_grown <= EPS:
                continue  # already overlapping at the start (bad estimate): ignore it
        rects.append((oy, ob_grown))
    out = []
    lat = stair.lateral_dir
    for direction, sgn in ((PushDirection.LEFT, 1.0), (PushDirection.RIGHT, -1.0)):
        y = cy + sgn * d  # box centre along the path
        lead = y + sgn * hb  # leading face
        if k >= 1:
            edge_fail = (lead > y_hi + EPS) if sgn > 0 else (lead < y_lo - EPS)
            walled = stair.wall_left if sgn > 0 else stair.wall_right
        else:  # on the ground: the stair block is the obstacle, the ground is navigable
            edge_fail = np.zeros(n, dtype=bool)
            walled = False
        collide = np.zeros(n, dtype=bool)
        if walled:
            collide |= edge_fail
            edge_fail = np.zeros(n, dtype=bool)
        for oy, ob in rects:
            collide |= np.abs(oy - y) < ob + hb - EPS
        fail = collide | edge_fail
        j = int(np.argmax(fail)) if fail.any() else n
        if j == 0:
            continue  # cannot move at all in this direction
        reason = (PrimitiveEnd.COLLISION if collide[j] else PrimitiveEnd.EDGE) if j < n else PrimitiveEnd.MAX_LENGTH
        vec = lat * sgn
        steps = np.concatenate([[0.0], d[:j]])
        path = tuple(box.translated(vec * s) for s in steps)
        start = box.center - vec * hb
        out.append(MovablePrimitive(direction=direction, direction_vec=vec, start=start, path=path, end_reason=reason))
    return tuple(out)


def end_offset(prim: MovablePrimitive) -> FloatArray:
    """Translation from the primitive's first to its last box (odom)."""
    return prim.end_box.center - prim.path[0].center
