"""Planning worlds without perception: scenes' nominal geometry, straight push primitives, random layouts.

Used by the planning tests and ``pedipush bench planning``; the product's primitives come from
perception (the method's incremental-translation generator).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pedipush.planning.foot_path import PlanningWorld
from pedipush.scene import ObjectKind, Scene
from pedipush.world import (
    MovablePrimitive,
    OrientedBox,
    PrimitiveEnd,
    PushDirection,
    Staircase,
    box_iou,
)

#: a box this far (m) past a tread's lateral extent counts as beyond it (numerical tolerance)
EDGE_TOL_M = 1e-9
#: random layouts: uniform ranges of the staircase's rise, run and width (m), its origin (odom, m),
#: step count and top landing depth (m); each draws up to LAYOUT_TRIES staircases for a usable push
LAYOUT_RISE_M = (0.15, 0.19)
LAYOUT_RUN_M = (0.27, 0.33)
LAYOUT_WIDTH_M = (1.0, 1.3)
LAYOUT_ORIGIN = (1.2, 0.0, 0.0)
LAYOUT_STEPS = 4
LAYOUT_LANDING_M = 0.8
LAYOUT_TRIES = 200
#: random layouts: 1 to LAYOUT_MAX_OBJECTS boxes; each box's along (at most the run less
#: LAYOUT_TREAD_SLACK_M), lateral and height sizes (m), yaw off the stairs (rad), its centre kept
#: LAYOUT_EDGE_KEEP_M inside the tread's sides and jittered up to LAYOUT_DEPTH_JITTER_M about its middle (m)
LAYOUT_MAX_OBJECTS = 3
LAYOUT_ALONG_M = (0.10, 0.26)
LAYOUT_TREAD_SLACK_M = 0.02
LAYOUT_LATERAL_M = (0.10, 0.30)
LAYOUT_HEIGHT_M = (0.10, 0.25)
LAYOUT_YAW_RAD = 0.12
LAYOUT_EDGE_KEEP_M = 0.2
LAYOUT_DEPTH_JITTER_M = 0.02


def staircase_from_scene(scene: Scene) -> Staircase:
    s = scene.staircase
    return Staircase(
        id=1,
        origin=np.array([s.origin[0], s.origin[1], 0.0]),
        yaw=s.origin[2],
        rise_m=s.rise_m,
        run_m=s.run_m,
        width_m=s.width_m,
        steps_seen=s.steps,
        wall_left=s.sides.wall_left,
        wall_right=s.sides.wall_right,
        total_steps=s.steps,
        top_landing_m=s.top_landing_m,
    )


def world_from_scene(scene: Scene) -> PlanningWorld:
    """The scene's nominal (un-randomised) staircase and objects as boxes, ids 1..N."""
    stairs = staircase_from_scene(scene)
    boxes: dict[int, OrientedBox] = {}
    for i, o in enumerate(scene.objects, start=1):
        along, lateral, height = o.dims
        x = scene.staircase.tread_center_x(o.step) + o.depth_m
        c = stairs.to_odom([[x, o.lateral_m, stairs.rise_m * o.step + height / 2]])[0]
        yaw = stairs.yaw + (0.0 if o.kind is ObjectKind.CAN else o.yaw_rad)
        boxes[i] = OrientedBox(c, np.array([along, lateral, height]), yaw)
    return PlanningWorld(stairs, boxes, float(stairs.origin[2]))


def _blocked(box: OrientedBox, others: list[OrientedBox], stairs: Staircase, step: int) -> PrimitiveEnd | None:
    if any(box_iou(box, o) > 0 for o in others):
        return PrimitiveEnd.COLLISION
    y = stairs.to_stair(box.bottom_corners())[:, 1]
    y_lo, y_hi = stairs.lateral_extent(step)
    if y.min() < y_lo - EDGE_TOL_M or y.max() > y_hi + EDGE_TOL_M:
        walled = (y.max() > y_hi and stairs.wall_left) or (y.min() < y_lo and stairs.wall_right)
        return PrimitiveEnd.COLLISION if walled else PrimitiveEnd.EDGE
    return None


def straight_primitive(
    world: PlanningWorld,
    target_id: int,
    direction: PushDirection,
    step: int,
    step_m: float = 0.01,
    max_length_m: float = 1.5,
) -> MovablePrimitive:
    """Push ``target_id`` along the tread in small translations until it would hit or fall."""
    stairs = world.staircase
    if stairs is None:
        raise ValueError("a straight push primitive needs a staircase")
    box = world.boxes[target_id]
    others = [b for i, b in world.boxes.items() if i != target_id]
    u = stairs.lateral_dir * (1.0 if direction is PushDirection.LEFT else -1.0)
    half = float(np.max((box.footprint() - box.center[:2]) @ u[:2]))
    start = box.center - u * half
    path = [box]
    end = PrimitiveEnd.MAX_LENGTH
    for k in range(1, int(max_length_m / step_m) + 1):
        nxt = box.translated(u * (k * step_m))
        why = _blocked(nxt, others, stairs, step)
        if why is not None:
            end = why
            break
        path.append(nxt)
    return MovablePrimitive(direction, u, start, tuple(path), end)


@dataclass(frozen=True)
class Layout:
    world: PlanningWorld
    target_id: int
    step: int
    primitive: MovablePrimitive


def random_layout(
    rng: np.random.Generator, min_push_m: float = 0.05, steps: tuple[int, ...] = (1, 2), gap_m: float = 0.12
) -> Layout:
    """A staircase (random sides, rise, run) with 1–3 boxes; one is the target with a push ≥ min.

    Objects keep ``gap_m`` between their footprints so a foot fits behind any of them.
    """
    for _ in range(LAYOUT_TRIES):
        rise, run, width = rng.uniform(*LAYOUT_RISE_M), rng.uniform(*LAYOUT_RUN_M), rng.uniform(*LAYOUT_WIDTH_M)
        sides = rng.choice(["open", "walled", "wall_left", "wall_right"])
        stairs = Staircase(
            id=1,
            origin=np.array(LAYOUT_ORIGIN),
            yaw=0.0,
            rise_m=rise,
            run_m=run,
            width_m=width,
            steps_seen=LAYOUT_STEPS,
            total_steps=LAYOUT_STEPS,
            top_landing_m=LAYOUT_LANDING_M,
            wall_left=sides in ("walled", "wall_left"),
            wall_right=sides in ("walled", "wall_right"),
        )
        boxes: dict[int, OrientedBox] = {}
        steps_of: dict[int, int] = {}
        for _k in range(int(rng.integers(1, LAYOUT_MAX_OBJECTS + 1))):
            step = int(rng.choice(steps))
            along_lo, along_hi = LAYOUT_ALONG_M
            size = np.array(
                [
                    rng.uniform(along_lo, min(along_hi, run - LAYOUT_TREAD_SLACK_M)),
                    rng.uniform(*LAYOUT_LATERAL_M),
                    rng.uniform(*LAYOUT_HEIGHT_M),
                ]
            )
            yaw = float(rng.uniform(-LAYOUT_YAW_RAD, LAYOUT_YAW_RAD))
            y = rng.uniform(-width / 2 + LAYOUT_EDGE_KEEP_M, width / 2 - LAYOUT_EDGE_KEEP_M)
            x = (step - 0.5) * run + rng.uniform(-LAYOUT_DEPTH_JITTER_M, LAYOUT_DEPTH_JITTER_M)
            c = stairs.to_odom([[x, y, rise * step + size[2] / 2]])[0]
            b = OrientedBox(c, size, stairs.yaw + yaw)
            y_st = stairs.to_stair(b.bottom_corners())
            if (np.abs(y_st[:, 1]) > width / 2 - gap_m).any() or not (
                ((step - 1) * run < y_st[:, 0]) & (y_st[:, 0] < step * run)
            ).all():
                continue
            grown = OrientedBox(b.center, b.size + np.array([2 * gap_m, 2 * gap_m, 0.0]), b.yaw)
            if any(box_iou(grown, o) > 0 for o in boxes.values()):
                continue  # keep room for the foot between objects
            i = len(boxes) + 1
            boxes[i] = b
            steps_of[i] = step
        if not boxes:
            continue
        world = PlanningWorld(stairs, boxes, 0.0)
        target = int(rng.choice(sorted(boxes)))
        direction = PushDirection.LEFT if rng.random() < 0.5 else PushDirection.RIGHT
        prim = straight_primitive(world, target, direction, steps_of[target])
        if prim.length_m >= min_push_m:
            return Layout(world, target, steps_of[target], prim)
    raise RuntimeError("could not draw a random layout with a usable push")
