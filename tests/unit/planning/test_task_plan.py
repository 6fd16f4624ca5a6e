"""Task plan: corridor objects first, shortest clearing push, statics avoided or blocking."""

from __future__ import annotations

import numpy as np
import pytest

from pedipush.planning.task_plan import PlanError, climb_corridor, explicit_plan, plan_tasks
from pedipush.world import (
    Movability,
    MovablePrimitive,
    ObjectStatus,
    OrientedBox,
    PrimitiveEnd,
    PushDirection,
    Staircase,
    WorldModel,
)


def stairs(width: float = 1.2) -> Staircase:
    return Staircase(
        id=1, origin=np.array([1.0, 0.0, 0.0]), yaw=0.0, rise_m=0.17, run_m=0.3, width_m=width, steps_seen=4
    )


def add(world: WorldModel, step: int, y: float, size_y: float = 0.25, static: bool = False, reach: float = 0.6) -> int:
    s = world.staircase()
    assert s is not None
    box = OrientedBox(np.array([1.0 + (step - 0.5) * 0.3, y, step * 0.17 + 0.1]), np.array([0.2, size_y, 0.2]), 0.0)
    obj = world.add_object(
        box,
        np.zeros((0, 3)),
        0.0,
        step_index=step,
        movability=Movability.STATIC if static else Movability.POTENTIALLY_MOVABLE,
    )
    if not static:
        prims = []
        for d, sign in ((PushDirection.LEFT, 1.0), (PushDirection.RIGHT, -1.0)):
            vec = np.array([0.0, sign, 0.0])
            limit = s.width_m / 2 - size_y / 2
            length = max(0.0, min(reach, limit - sign * y))
            path = tuple(box.translated(vec * t) for t in np.linspace(0, length, 5))
            start = box.center - vec * size_y / 2
            prims.append(MovablePrimitive(d, vec, start, path, PrimitiveEnd.EDGE))
        world.set_primitives(obj.id, tuple(prims))
    return obj.id


def test_orders_by_tread_and_picks_shortest_clearing_direction() -> None:
    w = WorldModel()
    w.set_staircase(stairs())
    high = add(w, 2, -0.05)  # slightly right of centre: pushing right clears sooner
    low = add(w, 1, 0.10)  # left of centre: pushing left clears sooner
    far = add(w, 1, 0.5, size_y=0.15)  # outside the corridor: no task
    plan = plan_tasks(w)
    assert plan.feasible
    assert [t.object_id for t in plan.tasks] == [low, high]
    assert far not in [t.object_id for t in plan.tasks]
    by_id = {t.object_id: t for t in plan.tasks}
    assert by_id[low].direction is PushDirection.LEFT
    assert by_id[high].direction is PushDirection.RIGHT
    # corridor is 0.7 m: box at y=0.10 (0.25 wide) spans -0.025..0.225 → push left 0.375 m
    assert by_id[low].clear_distance_m == pytest.approx(0.35 + 0.025, abs=1e-6)


def test_static_object_shifts_corridor_when_wide_enough() -> None:
    w = WorldModel()
    w.set_staircase(stairs(width=1.6))
    rock = add(w, 1, 0.45, static=True)
    plan = plan_tasks(w)
    assert plan.feasible and plan.tasks == ()
    assert plan.corridor_center_y_m + plan.corridor_width_m / 2 <= 0.45 - 0.125 + 1e-9
    assert rock in w


def test_static_object_blocks_narrow_stairs_with_reason() -> None:
    w = WorldModel()
    w.set_staircase(stairs(width=0.9))
    add(w, 1, 0.0, static=True)
    plan = plan_tasks(w)
    assert not plan.feasible
    assert "static objects" in plan.blocked_reason and "ids 1" in plan.blocked_reason


def test_no_staircase() -> None:
    assert "no staircase" in plan_tasks(WorldModel()).blocked_reason


def test_explicit_plan_parsing_and_errors() -> None:
    w = WorldModel()
    w.set_staircase(stairs())
    oid = add(w, 1, 0.0)
    plan = explicit_plan(w, f"{oid}:right")
    assert plan.tasks[0].direction is PushDirection.RIGHT
    bad = explicit_plan(w, "9:left")  # ids exist only after perception: infeasible, with the reason
    assert not bad.feasible and "no object with id 9" in bad.blocked_reason
    with pytest.raises(PlanError, match="expected ID:left"):
        explicit_plan(w, "1-up")


def test_climb_corridor_passes_the_objects_where_they_lie() -> None:
    w = WorldModel()
    w.set_staircase(stairs(width=1.0))
    add(w, 1, -0.27, size_y=0.35)  # pushed (short of) the right edge: spans -0.445..-0.095
    c = climb_corridor(w, prefer_y_m=0.0)
    assert c is not None
    center, width = c
    assert center - width / 2 >= -0.095 - 1e-9 and center + width / 2 <= 0.5 + 1e-9
    assert width >= 0.56 - 1e-9
    add(w, 2, 0.3, size_y=0.3)  # a second object on the left leaves no 0.56 m gap
    assert climb_corridor(w, prefer_y_m=0.0) is None


def test_climb_corridor_avoids_a_lost_object_where_it_was_last_seen() -> None:
    w = WorldModel()
    w.set_staircase(stairs(width=1.2))
    lost = add(w, 1, 0.35, size_y=0.2)  # pressed to the left edge, then lost: spans 0.25..0.45
    w.set_status(lost, ObjectStatus.LOST, "expected in view but not detected for 5 frames")
    c = climb_corridor(w, prefer_y_m=0.3)
    assert c is not None
    center, width = c
    assert center + width / 2 <= 0.25 + 1e-9
    w.set_status(lost, ObjectStatus.OFF_STAIRCASE, "re-detected beyond the tread's open edge")
    center, _ = climb_corridor(w, prefer_y_m=0.3) or (None, None)
    assert center == pytest.approx(0.25)  # the widest corridor nearest the preference


def test_objects_on_different_treads_go_to_one_wall_when_opposite_walls_leave_no_corridor() -> None:
    # a 1.1 m staircase: a 0.17 m object on tread 1 left of centre, a 0.30 m one on tread 2 right of
    # it. Each pushed the shorter way out of a central corridor (to opposite walls) leaves
    # 1.1 - 0.17 - 0.30 = 0.63 m at best; both pushed to one wall leave 1.1 - 0.30 = 0.80 m
    w = WorldModel()
    w.set_staircase(stairs(width=1.1))
    small = add(w, 1, 0.10, size_y=0.17)
    big = add(w, 2, -0.10, size_y=0.30)
    plan = plan_tasks(w)
    assert plan.feasible
    directions = {t.object_id: t.direction for t in plan.tasks}
    assert set(directions) == {small, big}
    assert directions[small] is directions[big]
    assert plan.corridor_width_m == pytest.approx(0.7)


def test_an_object_a_shifted_corridor_avoids_is_left_alone() -> None:
    # 1.6 m wide: a box at y = 0.30 intrudes into the central 0.7 m corridor, but a corridor right
    # of it (from -0.8 to 0.175) is 0.975 m wide: no push is needed
    w = WorldModel()
    w.set_staircase(stairs(width=1.6))
    add(w, 1, 0.30)
    plan = plan_tasks(w)
    assert plan.feasible and plan.tasks == ()
    assert plan.corridor_center_y_m + plan.corridor_width_m / 2 <= 0.30 - 0.125 + 1e-9
    assert plan.corridor_width_m == pytest.approx(0.7)


def test_no_choice_clears_a_corridor_pushes_for_the_widest_gap() -> None:
    # 0.9 m wide, two 0.3 m boxes on different treads (spans -0.27..0.03 and -0.03..0.27) whose
    # primitives reach only 0.05 m: no 0.56 m corridor can be made. Pushing one box 0.05 m
    # towards the other side opens 0.45 - 0.22 = 0.23 m, the widest any choice gets
    w = WorldModel()
    w.set_staircase(stairs(width=0.9))
    a = add(w, 1, 0.12, size_y=0.3, reach=0.05)
    b = add(w, 2, -0.12, size_y=0.3, reach=0.05)
    plan = plan_tasks(w)
    assert plan.feasible
    assert [(t.object_id, t.direction) for t in plan.tasks] in (
        [(a, PushDirection.RIGHT)],
        [(b, PushDirection.LEFT)],
    )
    assert "pushing as far as possible" in plan.tasks[0].reason
    assert plan.corridor_width_m == pytest.approx(0.23)
