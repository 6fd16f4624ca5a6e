"""The fused staircase: a walled side's tread extents are the wall plane, not a short measurement."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from pedipush.perception.settings import PerceptionConfig
from pedipush.perception.stairs.filter import WALL_CONTRADICT_M, WALL_LANDMARK_SIGHTINGS, StaircaseEstimator
from pedipush.perception.stairs.measurement import SideObservation, StairMeasurement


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


def _missed(edge_y_m: float) -> StairMeasurement:
    """A frame with the right side in view and no wall found there, its tread edge at ``edge_y_m``."""
    return dataclasses.replace(_frame(-0.55, True), right=SideObservation(True, False, edge_y_m))


def test_a_landmark_wall_is_forgotten_only_when_the_tread_runs_on_past_it() -> None:
    """Sighted in 5 frames, a wall is a landmark: 40 frames that do not find it but whose tread
    edge ends at its plane (close by, its upper part out of view) leave it a wall. Frames that
    measure the tread 10 cm past the plane contradict it: it goes."""
    est = StaircaseEstimator(PerceptionConfig())
    for _ in range(WALL_LANDMARK_SIGHTINGS):
        est.update(_frame(-0.55, True))
    for edge in (-0.55, -0.53, math.nan):
        for _ in range(40):
            st = est.update(_missed(edge))
        assert st.wall_right, f"a wall forgotten after 40 frames that found its tread edge at {edge}"
    for _ in range(20):
        st = est.update(_missed(-0.55 - WALL_CONTRADICT_M - 0.05))
    assert not st.wall_right
