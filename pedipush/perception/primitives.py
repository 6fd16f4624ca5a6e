"""Movable primitives: push left / right along the step by small box translations (the method)."""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence

import numpy as np

from pedipush.perception.settings import PerceptionConfig
from pedipush.world.geometry import FloatArray, OrientedBox, rot2
from pedipush.world.objects import MovablePrimitive, PrimitiveEnd, PushDirection
from pedipush.world.staircase import Staircase

log = logging.getLogger(__name__)
EPS = 1e-3  # overlaps below 1 mm are contact, not collision


#: the camera is taken at least this far in front of a box's front face (m; no division by 0)
MIN_CAMERA_DISTANCE_M = 0.05


def _stair_rect(box: OrientedBox, stair: Staircase) -> tuple[float, float, float, float]:
    """(cx, cy, half_along, half_lateral) of a box in the stair frame (box yaw ≈ stair yaw)."""
    c = (box.center[:2] - stair.origin[:2]) @ rot2(stair.yaw)
    dy = box.yaw - stair.yaw
    ca, sa = abs(math.cos(dy)), abs(math.sin(dy))
    a, b = box.size[0] / 2, box.size[1] / 2
    return float(c[0]), float(c[1]), a * ca + b * sa, a * sa + b * ca


def hidden_side_slack(
    box: OrientedBox, stair: Staircase, sensor_xyz: FloatArray | None, cap_m: float
) -> tuple[float, float]:
    """How far the real object may reach past its estimated box on its −y and +y sides (stair frame).

    The box comes from the visible surface. A lateral face turned away from the camera is not
    seen: the silhouette is the front edge, and behind it the object may fill the camera's
    shadow, a wedge that widens by depth·|Δy_camera| / Δx_camera towards the box's back
    (irregular objects such as rocks reach out at a hidden back corner). A face the camera
    sees gets no slack. Capped at ``cap_m``; zero without a sensor position.
    """
    if sensor_xyz is None:
        return 0.0, 0.0
    cx, cy, ha, hb = _stair_rect(box, stair)
    cam = (np.asarray(sensor_xyz, dtype=np.float64)[:2] - stair.origin[:2]) @ rot2(stair.yaw)
    dx = max(cx - ha - float(cam[0]), MIN_CAMERA_DISTANCE_M)  # camera in front of the box's front face
    depth = 2 * ha
    lo = depth * max(float(cam[1]) - (cy - hb), 0.0) / dx  # −y face hidden when the camera is at +y of it
    hi = depth * max((cy + hb) - float(cam[1]), 0.0) / dx
    return min(lo, cap_m), min(hi, cap_m)


def primitive_tracer(
    cfg: PerceptionConfig,
) -> Callable[[OrientedBox, Staircase, int, Sequence[OrientedBox], FloatArray | None], tuple[MovablePrimitive, ...]]:
    """:func:`movable_primitives` with ``cfg`` bound, for the tracker to trace a model box's."""

    def trace(
        box: OrientedBox,
        stair: Staircase,
        step_index: int,
        others: Sequence[OrientedBox],
        sensor_xyz: FloatArray | None,
    ) -> tuple[MovablePrimitive, ...]:
        return movable_primitives(box, stair, step_index, others, cfg, sensor_xyz)

    return trace


def movable_primitives(
    box: OrientedBox,
    stair: Staircase,
    step_index: int,
    others: Sequence[OrientedBox],
    cfg: PerceptionConfig,
    sensor_xyz: FloatArray | None = None,
) -> tuple[MovablePrimitive, ...]:
    """Push-left and push-right primitives of ``box`` resting on tread ``step_index``.

    The path starts at the box's pose and is traced by translations of ``primitive_step_m``
    along stair ±y. It ends at the last pose before (1) the box would come within the safety
    margin of a wall or another object (stair structure it already touches does not count) or
    (2) a bottom vertex would leave the navigable surface (the tread's lateral extent; the
    ground off the stair). The contact point is the centre of the face farthest from the motion.

    Safety margin to another object: ``primitive_clearance_m`` (the bottom band that the
    labeller gives to the tread and the percentile trim hide a few cm of sloped sides) plus,
    with ``sensor_xyz``, the camera-shadow slack of both boxes' faces that meet
    (:func:`hidden_side_slack`): estimated boxes cover only what the camera sees.
    """
    cx, cy, ha, hb = _stair_rect(box, stair)
    k = step_index
    y_lo, y_hi = stair.lateral_extent(max(k, 1))
    y_lo, y_hi = y_lo - stair.y_center_m, y_hi - stair.y_center_m
    cy -= stair.y_center_m
    n = math.ceil(cfg.primitive_max_length_m / cfg.primitive_step_m)
    d = np.arange(1, n + 1) * cfg.primitive_step_m
    cap = cfg.primitive_hidden_slack_max_m
    own_lo, own_hi = hidden_side_slack(box, stair, sensor_xyz, cap)
    rects: list[tuple[float, float]] = []  # (centre y, grown half width) per obstacle in the lane
    for o in others:
        ox, oy, oa, ob = _stair_rect(o, stair)
        oy -= stair.y_center_m
        if o.top_z <= box.bottom_z + EPS or o.bottom_z >= box.top_z - EPS:
            continue  # no height overlap: the box passes over/under it
        if abs(ox - cx) >= oa + ha - EPS:
            continue  # not in the box's lane along the step
        o_lo, o_hi = hidden_side_slack(o, stair, sensor_xyz, cap)
        # an obstacle at +y meets the box's +y face with its −y face, and vice versa
        slack = o_lo + own_hi if oy > cy else o_hi + own_lo
        ob_grown = ob + cfg.primitive_clearance_m + slack
        if abs(oy - cy) < ob_grown + hb - EPS:
            ob_grown = abs(oy - cy) - hb  # closer than the margin already: only no overlap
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
        path = box.translated_many(steps[:, None] * vec)
        start = box.center - vec * hb
        out.append(MovablePrimitive(direction=direction, direction_vec=vec, start=start, path=path, end_reason=reason))
    return tuple(out)
