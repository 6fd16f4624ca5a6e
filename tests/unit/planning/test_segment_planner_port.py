"""The executor's SegmentPlanner port backed by the foot path planners."""

from __future__ import annotations

import numpy as np
import pytest

from pedipush.config import DEFAULT_SCENE, load_scene
from pedipush.planning import executor_ports as ports
from pedipush.planning.foot_path import PlanningWorld
from pedipush.planning.foot_path_planners import ExecutorSegmentPlanner
from pedipush.planning.foot_path_worlds import straight_primitive, world_from_scene
from pedipush.planning.settings import PlanningConfig
from pedipush.world import PushDirection, WorldModel


def _world() -> tuple[WorldModel, int]:
    w0 = world_from_scene(load_scene(DEFAULT_SCENE))
    assert w0.staircase is not None
    wm = WorldModel()
    wm.set_staircase(w0.staircase)
    obj = wm.add_object(w0.boxes[1], np.zeros((0, 3)), 0.0)
    return wm, obj.id


def test_successive_segments_cover_the_primitive() -> None:
    wm, oid = _world()
    prim = straight_primitive(PlanningWorld.from_world_model(wm), oid, PushDirection.RIGHT, 1)
    port = ExecutorSegmentPlanner(PlanningConfig())
    first = port.plan_segment(wm, oid, prim, 0.0, prim.length_m)
    assert first.leg == "fl" and first.push_from_m == 0.0
    assert 0.2 < first.push_to_m <= 0.30 + 1e-9
    assert np.allclose(first.approach.at(first.approach.duration_s), first.push.at(0.0))
    second = port.plan_segment(wm, oid, prim, first.push_to_m, prim.length_m)
    assert second.push_from_m == pytest.approx(first.push_to_m)
    assert second.push_to_m == pytest.approx(prim.length_m)
    # the second stance is shifted along the push (stair -y)
    assert second.body_pose.y < first.body_pose.y - 0.1
    short = port.plan_segment(wm, oid, prim, 0.0, 0.1)
    assert short.push_to_m == pytest.approx(0.1)


def test_failures_become_the_executors_planning_error() -> None:
    wm, oid = _world()
    prim = straight_primitive(PlanningWorld.from_world_model(wm), oid, PushDirection.LEFT, 1)
    with pytest.raises(ports.PlanningError, match="past the primitive's end"):
        ExecutorSegmentPlanner(PlanningConfig()).plan_segment(wm, oid, prim, prim.length_m, prim.length_m)
