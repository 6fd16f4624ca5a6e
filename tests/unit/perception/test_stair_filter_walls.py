"""The fused staircase: a walled side's tread extents are the wall plane, and a hidden open edge is
not a narrower staircase."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from synthetic_stairs import cloud, staircase

from hal.types import PointCloudFrame
from pedipush.perception.pipeline import Perception
from pedipush.perception.settings import PerceptionConfig
from pedipush.perception.stairs.filter import StaircaseEstimator
from pedipush.perception.stairs.measurement import SideObservation, StairMeasurement
from pedipush.world.staircase import Staircase


def _frame(right_edge_step2: float, right_wall: bool | None) -> StairMeasurement:
    steps = {i: (0.18 * i, right_edge_step2 if i == 2 else -0.55, 0.55, (i - 1) * 0.29, i * 0.29) for i in (1, 2, 3)}
    return StairMeasurement(
        origin=np.array([1.2, 0.0, 0.0]),
        yaw=0.0,
        rise_m=0.18,
        run_m=0.29,
        width_m=1.1,
        ground_z=0.0,
        steps=steps,
        left=SideObservation(True, True, 0.55),
        right=SideObservation(right_wall is not None, right_wall, -0.55 if right_wall else math.nan),
        steps_seen=3,
        n_risers=3,
        n_treads=3,
        sigma={"yaw": 0.02, "rise": 0.01, "run": 0.02, "origin": 0.01, "width": 0.01},
    )


def test_walled_side_extent_is_the_wall_plane() -> None:
    est = StaircaseEstimator(PerceptionConfig())
    est.update(_frame(-0.55, True))
    # a box against the right wall on tread 2 hides the tread's end in the next frames, where
    # the wall is out of view: the measured edge of tread 2 is 5 cm short of the wall
    for _ in range(4):
        st = est.update(_frame(-0.50, None))
    assert st.wall_right and st.wall_left
    lo, hi = st.lateral_extent(2)
    assert math.isclose(lo, -0.55, abs_tol=1e-6) and math.isclose(hi, 0.55, abs_tol=1e-6)
    # without a wall the measured edge stands
    open_est = StaircaseEstimator(PerceptionConfig())
    for _ in range(3):
        st = open_est.update(_frame(-0.50, False))
    assert not st.wall_right and math.isclose(st.lateral_extent(2)[0], -0.50, abs_tol=1e-6)


def test_a_wall_seen_outlasts_as_many_frames_that_miss_it() -> None:
    """Seen in 3 frames, then missed in 10 (edge-on, close by, behind an object): still a wall. A
    side that keeps showing no wall is open in the end."""
    est = StaircaseEstimator(PerceptionConfig())
    for _ in range(3):
        est.update(_frame(-0.55, True))
    for _ in range(10):
        st = est.update(_frame(-0.55, False))
    assert st.wall_right
    for _ in range(10):
        st = est.update(_frame(-0.55, False))
    assert not st.wall_right  # a side that keeps showing no wall is open in the end


def _hidden_right_end(frame: PointCloudFrame, st: Staircase, hidden_m: float) -> PointCloudFrame:
    """The frame without the last ``hidden_m`` of every tread's right end (and the riser below it):
    an object at the edge, or the robot's own legs, hides them."""
    p = st.to_stair(frame.points)
    keep = ~((p[:, 0] >= -0.01) & (p[:, 2] > 0.05) & (p[:, 1] < -st.width_m / 2 + hidden_m))
    return replace(frame, points=frame.points[keep])


def test_an_open_edge_hidden_in_a_view_does_not_narrow_the_staircase() -> None:
    """Seen whole, then in frames whose right tread ends are hidden (20 cm): the fused staircase
    keeps its width and edge; the same hidden frames alone measure it 20 cm narrower."""
    st = staircase(yaw=0.0, width=1.1, origin=(1.5, 0.0))
    full = cloud(st, seed=1)
    hidden = [_hidden_right_end(cloud(st, seed=2 + k), st, 0.2) for k in range(8)]
    per = Perception()
    per.process(full)
    for f in hidden:
        res = per.process(f)
    assert res.staircase is not None and res.measurement is not None
    assert not res.measurement.right.in_view and math.isnan(res.measurement.width_m)
    assert abs(res.staircase.width_m - 1.1) < 0.03
    lo, hi = res.staircase.lateral_extent(2)
    assert abs(lo + 0.55) < 0.03 and abs(hi - 0.55) < 0.03
    alone = Perception().process(hidden[0]).measurement
    assert alone is not None and abs(alone.width_m - 0.9) < 0.03
