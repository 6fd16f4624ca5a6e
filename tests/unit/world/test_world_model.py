"""WorldModel API: ids, snapshots, primitives, movability, listeners."""

from __future__ import annotations

import numpy as np

from pedipush.world import Movability, ObjectStatus, OrientedBox, WorldModel, box_iou


def _box(x: float = 1.0) -> OrientedBox:
    return OrientedBox(np.array([x, 0.0, 0.1]), np.array([0.2, 0.3, 0.2]), 0.3)


def test_ids_snapshots_and_events() -> None:
    world = WorldModel()
    events: list[tuple[str, int]] = []
    world.subscribe(lambda e, o: events.append((e, o.id)))
    a = world.add_object(_box(), np.zeros((5, 3)), 1.0)
    b = world.add_object(_box(2.0), np.zeros((5, 3)), 1.0)
    assert (a.id, b.id) == (1, 2) and len(world.objects()) == 2 and 1 in world
    world.set_status(1, ObjectStatus.PREDICTED, "pushed")
    assert a.status is ObjectStatus.VISIBLE  # snapshots are immutable
    assert world.get(1).status is ObjectStatus.PREDICTED
    world.set_movability(2, Movability.STATIC, "stalled")
    assert world.get(2).movability is Movability.STATIC and world.get(2).primitives == ()
    world.remove_object(1, "gone")
    assert 1 not in world and [e for e, _ in events] == ["added", "added", "status", "movability", "removed"]


def test_box_iou_and_contains() -> None:
    a = _box()
    assert abs(box_iou(a, a) - 1.0) < 1e-9 and box_iou(a, _box(5.0)) == 0.0
    assert 0.0 < box_iou(a, a.translated([0.1, 0, 0])) < 1.0
    assert a.contains([[1.0, 0.0, 0.1]]).all() and not a.contains([[1.5, 0, 0.1]]).any()
