"""Chain pushes: neighbours pressed against an object are carried off an open side with it."""

from __future__ import annotations

import numpy as np

from pedipush.planning.chain import CHAIN_GAP_M, chain_push
from pedipush.world import OrientedBox, PrimitiveEnd, PushDirection, Staircase, WorldModel


def world(ys: list[float], wall_right: bool = False, widths: list[float] | None = None) -> tuple[WorldModel, list[int]]:
    """Boxes 0.2 m deep, 0.25 m (``widths``) wide at lateral ``ys`` on tread 1 of a 1.2 m wide staircase."""
    w = WorldModel()
    w.set_staircase(Staircase(1, np.array([1.0, 0.0, 0.0]), 0.0, 0.17, 0.3, 1.2, 4, wall_right=wall_right))
    ids = [
        w.add_object(
            OrientedBox(np.array([1.15, y, 0.27]), np.array([0.2, wd, 0.2]), 0.0),
            np.zeros((0, 3)),
            0.0,
            step_index=1,
        ).id
        for y, wd in zip(ys, widths or [0.25] * len(ys), strict=True)
    ]
    return w, ids


def test_a_pair_with_no_room_between_is_pushed_from_its_free_faces() -> None:
    w, (a, b) = world([0.15, -0.14])  # 4 cm apart: a on the left (+y), b on the right
    right = chain_push(w, a)
    assert right is not None and right.direction is PushDirection.RIGHT and right.carried_ids == (b,)
    assert right.primitive.end_reason is PrimitiveEnd.EDGE
    carried = right.carried[0]
    assert carried.primitive.end_reason is PrimitiveEnd.EDGE
    assert carried.lead_m == np.float64(0.25).item()  # a's width: its far face pushes b
    # a's push ends with its own far face at the right edge (b has gone over it)
    end = right.primitive.path[-1].center[1] - 0.125
    assert abs(end - (-0.6)) < 0.011
    left = chain_push(w, b)
    assert left is not None and left.direction is PushDirection.LEFT and left.carried_ids == (a,)


def test_no_chain_towards_a_wall_or_without_a_neighbour_in_front() -> None:
    w, (a, b) = world([0.15, -0.14], wall_right=True)
    assert chain_push(w, a) is None  # b would end pressed against the wall, a short of the edge
    assert chain_push(w, b) is not None
    far = 0.125 * 2 + CHAIN_GAP_M + 0.02
    w2, (c, d) = world([0.15, 0.15 - far])
    assert chain_push(w2, c) is None and chain_push(w2, d) is None  # room for the foot between them


def test_a_chain_stopped_short_of_the_edge_is_no_chain() -> None:
    # a third object 18 cm right of b (room for the foot): a would push b into it
    w, (a, b, _c) = world([0.15, -0.14, -0.5], widths=[0.25, 0.25, 0.1])
    assert chain_push(w, a) is None
    left = chain_push(w, b)
    assert left is not None and left.direction is PushDirection.LEFT and left.carried_ids == (a,)
