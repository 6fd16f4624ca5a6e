"""Stance model on stairs: footholds off the edges, pitch, tripod raise, shin clearance, walls."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pedipush.config import load_scene
from pedipush.planning.executor_motion import approach_route
from pedipush.planning.foot_path_worlds import straight_primitive, world_from_scene
from pedipush.planning.legs import (
    SHANK,
    SHANK_RADIUS_M,
    BodyPose,
    UnreachableError,
    leg_fk,
    leg_ik,
    leg_knee,
    reach_margin,
    reach_margin_point,
    shank_points,
)
from pedipush.planning.settings import PlanningConfig
from pedipush.planning.settings_executor import ExecutorSettings
from pedipush.planning.stance import (
    FOOT_RADIUS_M,
    HIP_X,
    body_clear_of,
    foothold,
    push_points,
    reachable_segment,
    shank_clearance,
    shank_margin,
    stance_pose,
    standing_feet,
    straight_walk_clear,
)
from pedipush.world import OrientedBox, PushDirection, Staircase
from pedipush.world.geometry import SE2

CFG = PlanningConfig(stance_on_terrain=True)


def steep(sides: str = "open") -> Staircase:
    return Staircase(
        1, np.array([1.2, 0.0, 0.0]), 0.0, 0.21, 0.25, 0.9, 8, wall_right=sides == "wall_right", total_steps=8
    )


def test_pitched_body_pose_round_trips_and_the_scalar_reach_agrees() -> None:
    body = BodyPose(0.9, -0.2, 0.3, 0.55, -0.33)
    pts = np.random.default_rng(0).uniform([1.2, -0.4, 0.2], [1.6, 0.2, 0.6], (20, 3))
    assert np.allclose(body.to_odom(body.to_body(pts)), pts)
    assert np.allclose(body.matrix()[:3, :3] @ body.matrix()[:3, :3].T, np.eye(3))
    vec = reach_margin("fl", body, pts, CFG)
    assert np.allclose(vec, [reach_margin_point("fl", body, tuple(p), CFG) for p in pts], atol=1e-9)
    # nose up (pitch < 0): a point straight ahead in the body frame lies above the body in odom
    assert body.to_odom([[0.5, 0.0, 0.0]])[0, 2] > body.z + 0.1


def test_the_sampled_shank_reads_a_tread_nose_within_the_graze() -> None:
    """gen-100-0032 (development seeds): a shin pressing tread 1's nose at 46 N read 3.5 mm clear
    with 8 samples along the lower leg (the nose fell between two); exact, it was 0.3 mm. The
    samples must read a nose the capsule touches, or just clears, at most 2.5 mm (under the 5 mm
    graze) farther than it is."""
    s = steep()
    rng = np.random.default_rng(5)
    body = BodyPose(0.95, -0.1, 0.0, 0.45, 0.0)
    feet = np.column_stack([rng.uniform(1.35, 1.6, 3000), rng.uniform(0.0, 0.1, 3000), rng.uniform(0.2, 0.35, 3000)])
    exact = shank_clearance(s, shank_points("fl", body, feet, 400)).min(axis=1)
    sampled = shank_clearance(s, shank_points("fl", body, feet)).min(axis=1)
    near = (exact >= SHANK_RADIUS_M) & (exact < SHANK_RADIUS_M + 0.01)  # the capsule touching or just clear
    assert near.sum() > 20
    assert float((sampled - exact)[near].max()) <= 0.0025


def test_knee_is_one_shank_from_the_foot() -> None:
    q = np.array([[0.1, 0.9, -1.6], [-0.2, 0.4, -2.2], [0.0, 1.04, -1.8]])
    for leg in ("fl", "fr"):
        foot, knee = leg_fk(leg, q), leg_knee(leg, q)
        assert np.allclose(np.linalg.norm(foot - knee, axis=1), SHANK)
        q2, _ = leg_ik(leg, foot)
        assert np.allclose(leg_knee(leg, q2), knee, atol=1e-6)


def test_footholds_stay_off_tread_edges() -> None:
    s = steep()
    f = foothold(s, [1.22, 0.0], 0.0)  # nominally 2 cm onto tread 1: moved 6 cm clear of both edges
    x = float(f[0]) - 1.2
    assert (f[2] == pytest.approx(0.21) and 0.06 <= x <= 0.25 - 0.06) or (f[2] == 0.0 and x <= -0.06)


def test_stance_with_front_feet_a_tread_up_is_pitched() -> None:
    s = steep()
    body = stance_pose(s, 0.97, -0.17, 0.0, 0.0, CFG)
    assert -body.pitch == pytest.approx(math.atan2(0.21, 2 * HIP_X), abs=1e-6)  # nose up by the rise
    flat = stance_pose(s, 0.5, 0.0, 0.0, 0.0, CFG)  # all four feet on the ground
    assert flat.pitch == 0.0
    assert body.z - flat.z == pytest.approx(0.21 / 2)  # over the mean foot height


def test_shank_clearance_is_signed_around_the_nose() -> None:
    s = steep()
    nose = np.array([1.2 + 0.25, 0.0, 0.42])  # nose of tread 2
    offsets = np.array([[0.0, 0.0, 0.05], [-0.05, 0.0, 0.0], [0.05, 0.0, -0.02]])  # above, in front, inside
    c = shank_clearance(s, nose + offsets)
    assert c[0] == pytest.approx(0.05) and c[1] == pytest.approx(0.05) and c[2] < 0
    beside = shank_clearance(s, np.array([[1.5, 0.6, 0.1]]))  # beside the stairs: only the ground counts
    assert beside[0] == pytest.approx(0.1)


def test_shin_limits_the_push_on_steep_stairs_and_a_higher_body_would_clear_it() -> None:
    """The steep scene's tread-2 box pushed right from a stance on tread 1 (the failing case of the
    last session): at standing height the shin comes down on tread 2's nose part-way through the
    push, so the segment ends there; the same stance 6 cm higher keeps the shin clear throughout."""
    w = world_from_scene(load_scene("configs/scenes/steep-rock-box.yaml"))
    prim = straight_primitive(w, 2, PushDirection.RIGHT, 2)
    body = stance_pose(w.staircase, 0.965, -0.17, 0.0, 0.0, CFG)
    high = BodyPose(body.x, body.y, body.yaw, body.z + 0.06, body.pitch)
    pts = push_points(prim, np.linspace(0.0, prim.length_m, 12), CFG)
    assert shank_margin("fl", body, pts, w.staircase, CFG).min() < 0
    assert shank_margin("fl", high, pts, w.staircase, CFG).min() >= 0
    short = reachable_segment(prim, "fl", body, CFG, stairs=w.staircase)
    assert short.length_m < prim.length_m - 0.1
    assert reachable_segment(prim, "fl", high, CFG, stairs=w.staircase).length_m == pytest.approx(prim.length_m)
    with pytest.raises(UnreachableError, match="shin would press"):
        reachable_segment(prim, "fl", body, CFG, d0_m=short.d1_m + 0.02, stairs=w.staircase)


def test_stances_keep_the_legs_off_the_walls() -> None:
    s = steep("wall_right")
    free = body_clear_of([], s)
    assert free(BodyPose(0.9, -0.15, 0.0, 0.46))
    assert not free(BodyPose(0.9, -0.21, 0.0, 0.46))  # right legs within 6 cm of the wall at -0.45
    assert body_clear_of([], steep())(BodyPose(0.9, -0.21, 0.0, 0.46))  # open sides: no wall
    # in front of the staircase the body may stand wide of the wall's line, but not once its
    # front reaches past the first riser, beside the wall
    x0 = float(s.origin[0])
    assert free(BodyPose(x0 - 0.55, -0.47, 0.0, 0.46))
    assert not free(BodyPose(x0 - 0.17, -0.47, 0.0, 0.46))


def _can_on_tread_1(s: Staircase, x_stair: float, height_m: float) -> OrientedBox:
    c = s.to_odom([[x_stair, 0.0, s.rise_m + height_m / 2]])[0]
    return OrientedBox(c, np.array([0.16, 0.16, height_m]), s.yaw)


def test_a_stance_whose_walk_in_sweeps_the_body_through_an_object_is_not_free() -> None:
    """gen-200-0054: a stance 12 cm past the first riser, a 0.29 m can on tread 1 under the body's
    front. Standing there, the body is high enough over it; on the walk in, with the hind feet
    still on the ground, the body's nose is 0.46 m up and met the can's top (0.50 m). A 0.10 m
    can under the same stance is clear all the way; so is the tall can for a stance that stays in
    front of the stairs."""
    s = steep()
    x0 = float(s.origin[0])
    stance = BodyPose(x0 + 0.12, 0.0, 0.0, 0.8)
    line = ExecutorSettings().approach_line_m
    assert not body_clear_of([_can_on_tread_1(s, 0.18, 0.29)], s, step_in_from_m=line)(stance)
    assert body_clear_of([_can_on_tread_1(s, 0.18, 0.10)], s, step_in_from_m=line)(stance)
    assert body_clear_of([_can_on_tread_1(s, 0.18, 0.29)], s, step_in_from_m=line)(BodyPose(x0 - 0.6, 0.0, 0.0, 0.5))


def test_a_stance_whose_walk_in_puts_a_foot_on_an_object_is_not_free() -> None:
    """gen-100-0050 (development seeds): a 0.14 m box pushed along tread 1 lay where the front
    feet pass on the walk into the next object's stance; the walker refused the foothold and the
    task failed. The stance (hind
    feet on tread 2) has every foot clear of a low can on tread 1 under the fl foot's line, but
    the walk in along the stairs brings the fl foot down on it. The same can outside the fl foot's
    line and the body's side is clear all the way."""
    s = steep()
    x0 = float(s.origin[0])
    stance = BodyPose(x0 + 0.7, 0.0, 0.0, 0.8)
    line = ExecutorSettings().approach_line_m

    def low_can(lateral_m: float) -> OrientedBox:
        return OrientedBox(s.to_odom([[0.12, lateral_m, s.rise_m + 0.04]])[0], np.array([0.16, 0.16, 0.08]), s.yaw)

    under_fl = low_can(float(standing_feet(stance, s)[0, 1]))
    assert body_clear_of([under_fl], s)(stance)  # at the stance itself every foot is clear of it
    assert not body_clear_of([under_fl], s, step_in_from_m=line)(stance)
    # clear of the fl foot sphere by 4.8 cm (at 0.30, 1.8 cm: clear of its centre before session 25,
    # within the walk-in clearance of the sphere now)
    assert body_clear_of([low_can(0.33)], s, step_in_from_m=line)(stance)
    assert not body_clear_of([low_can(0.30)], s, step_in_from_m=line)(stance)


def test_the_stance_model_caps_the_body_pitch_as_the_walker_does() -> None:
    """The stance prediction mirrors how the sim's walker (Spot's locomotion stand-in) stands on
    stairs: the same pitch cap."""
    from pedipush.planning.stance import STANCE_MAX_PITCH_RAD
    from sim_backend.locomotion import MAX_PITCH_RAD

    assert STANCE_MAX_PITCH_RAD == MAX_PITCH_RAD


def test_a_small_sideways_stance_change_walks_straight_only_when_that_walk_is_clear() -> None:
    """gen-100-0017 (development seeds): after a can was pushed to the right side of tread 1, the
    next stance was 7 cm further left and 18 cm further up; the straight walk there (a small
    sideways change) brought a foot down on the can, and the walker refused it. The route
    now walks straight only when that walk keeps the body and feet clear of the known objects;
    otherwise it backs off to the approach line, moves sideways and steps in (what the stance
    was checked for)."""
    s = steep()
    x0 = float(s.origin[0])
    line = ExecutorSettings().approach_line_m
    here, there = SE2(x0 - 0.3, -0.08, 0.0), SE2(x0 + 0.1, 0.0, 0.0)
    assert approach_route(s, here, there, line) == [there]  # nothing known in the way
    # a low can under the fr foot halfway along the walk (not where it stands at either end)
    fr_halfway = standing_feet(BodyPose((here.x + there.x) / 2, (here.y + there.y) / 2, 0.0, 0.8), s)[1]
    can = OrientedBox(fr_halfway - [0.0, 0.0, FOOT_RADIUS_M - 0.04], np.array([0.06, 0.06, 0.08]), 0.0)
    assert body_clear_of([can], s)(BodyPose(there.x, there.y, 0.0, 0.8))
    assert not straight_walk_clear([can], s, (here.x, here.y, 0.0), (there.x, there.y, 0.0))
    route = approach_route(s, here, there, line, [can])
    assert len(route) == 3 and route[-1] == there
    assert all(float(s.to_stair([[p.x, p.y, 0.0]])[0, 0]) == pytest.approx(-line) for p in route[:2])
    far = OrientedBox(np.array([x0 + 0.15, 0.4, s.rise_m + 0.04]), np.array([0.1, 0.1, 0.08]), 0.0)
    assert approach_route(s, here, there, line, [far]) == [there]  # a can off the walk's way
