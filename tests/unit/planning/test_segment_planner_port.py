"""The executor's SegmentPlanner port backed by the foot path planners."""

from __future__ import annotations

import math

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


def test_a_raised_push_carries_the_foot_higher_or_says_it_cannot() -> None:
    """After a leg caught on the approach the executor asks for the push higher: the whole push
    runs that much higher; on an object too low for it the port says so (a PlanningError)."""
    wm, oid = _world()
    prim = straight_primitive(PlanningWorld.from_world_model(wm), oid, PushDirection.RIGHT, 1)
    port = ExecutorSegmentPlanner(PlanningConfig())
    low = port.plan_segment(wm, oid, prim, 0.0, prim.length_m)
    box = prim.path[0]
    cap = box.bottom_z + 0.6 * float(box.size[2])
    raise_m = min(0.03, cap - box.bottom_z - PlanningConfig().push_height_m)
    assert raise_m >= 0.01, "the default scene's box is tall enough for a raised push"
    high = port.plan_segment(wm, oid, prim, 0.0, prim.length_m, push_raise_m=raise_m)
    assert np.allclose(low.push.points[:, 2], low.push.points[0, 2])  # a level push
    assert np.allclose(high.push.points[:, 2], low.push.points[0, 2] + raise_m)
    at_cap = ExecutorSegmentPlanner(PlanningConfig(push_height_m=cap - box.bottom_z))  # pushes at 0.6 × height
    with pytest.raises(ports.PlanningError, match="cannot go higher"):
        at_cap.plan_segment(wm, oid, prim, 0.0, prim.length_m, push_raise_m=0.03)


def test_a_push_at_the_top_edge_runs_just_below_the_object_top() -> None:
    """After a push whose foot met nothing (a hollow frame's open side) the executor asks for the
    top edge (push_raise_m = inf): the foot centre runs ``top_push_below_m`` under the top."""
    wm, oid = _world()
    prim = straight_primitive(PlanningWorld.from_world_model(wm), oid, PushDirection.RIGHT, 1)
    top = ExecutorSegmentPlanner(PlanningConfig()).plan_segment(
        wm, oid, prim, 0.0, prim.length_m, push_raise_m=math.inf
    )
    box = prim.path[0]
    assert np.allclose(top.push.points[:, 2], box.bottom_z + float(box.size[2]) - PlanningConfig().top_push_below_m)
