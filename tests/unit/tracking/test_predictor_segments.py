"""A push that starts part-way along its primitive (later segment or retry) predicts from there."""

from __future__ import annotations

import numpy as np
import pytest

from pedipush.tracking.predictors import OpenLoopPredictor, ProprioceptivePredictor
from pedipush.world import MovablePrimitive, OrientedBox, PrimitiveEnd, PushDirection


def primitive() -> MovablePrimitive:
    box = OrientedBox(np.array([1.35, 0.0, 0.27]), np.array([0.22, 0.26, 0.2]), 0.0)
    v = np.array([0.0, 1.0, 0.0])
    path = tuple(box.translated(v * d) for d in np.linspace(0.0, 0.42, 43))
    return MovablePrimitive(PushDirection.LEFT, v, box.center - v * 0.13, path, PrimitiveEnd.EDGE)


@pytest.mark.parametrize("done_m", [0.0, 0.29])
def test_second_segment_prediction_starts_at_the_current_box(done_m: float) -> None:
    prim = primitive()
    now = prim.box_at(done_m)  # where vision saw the box after the earlier segment
    pred = ProprioceptivePredictor(contact_offset_m=0.036)
    state = pred.begin(now, prim)
    assert state.box().center == pytest.approx(now.center)
    foot = prim.contact_at(0.40) - prim.direction_vec * 0.036  # foot centre behind the face
    state = pred.end(pred.contact(state, foot))
    assert state.box().center == pytest.approx(prim.box_at(0.40).center, abs=1e-9)


def test_open_loop_second_segment_ends_at_the_primitive_end() -> None:
    prim = primitive()
    pred = OpenLoopPredictor()
    state = pred.end(pred.begin(prim.box_at(0.29), prim))
    assert state.box().center == pytest.approx(prim.end_box.center, abs=1e-9)
