"""Leg kinematics, reach, leg selection and push segmentation (pedipush.planning.legs)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from pedipush.planning.foot_path_worlds import straight_primitive, world_from_scene
from pedipush.planning.legs import (
    FOOT_RADIUS_M,
    FRONT_LEGS,
    LIMITS,
    STANDING,
    BodyPose,
    ReachTable,
    UnreachableError,
    leg_fk,
    leg_ik,
    reach_margin,
    rest_foot,
    standing_height,
)
from pedipush.planning.settings import PlanningConfig
from pedipush.planning.stance import choose_stance, reachable_segment, select_leg
from pedipush.scene import Scene
from pedipush.world import PushDirection

CFG = PlanningConfig()


def _scene(lateral: float = 0.0, width: float = 1.2, sides: str = "open") -> Scene:
    return Scene.model_validate(
        {
            "name": "t",
            "staircase": {"steps": 3, "rise_m": 0.17, "run_m": 0.30, "width_m": width, "sides": sides},
            "objects": [{"kind": "box", "size_m": [0.22, 0.24, 0.20], "mass_kg": 1.5, "step": 1, "lateral_m": lateral}],
        }
    )


@pytest.mark.parametrize("leg", FRONT_LEGS)
def test_ik_inverts_fk(leg: str) -> None:
    rng = np.random.default_rng(3)
    q = rng.uniform(LIMITS[:, 0] + 0.05, LIMITS[:, 1] - 0.05, size=(500, 3))
    q[:, 1] = rng.uniform(0.0, 1.6, 500)  # foot below the hip (the branch the IK solves for)
    p = leg_fk(leg, q)
    q2, margin = leg_ik(leg, p)
    assert np.abs(leg_fk(leg, q2) - p).max() < 1e-9
    ok = margin > 0
    assert ok.mean() > 0.9
    assert np.abs(q2[ok] - q[ok]).max() < 1e-6


def test_fk_matches_pinocchio_model() -> None:
    rb = pytest.importorskip("pedipush.control.rigid_body")
    model = rb.RigidBodyModel()
    rng = np.random.default_rng(5)
    for _ in range(20):
        j = np.tile(STANDING, 4) + rng.uniform(-0.4, 0.4, 12)
        feet = model.foot_positions_body(j)
        assert np.allclose(feet[0], leg_fk("fl", j[0:3])[0], atol=1e-9)
        assert np.allclose(feet[1], leg_fk("fr", j[3:6])[0], atol=1e-9)


def test_standing_pose_and_lateral_travel() -> None:
    assert 0.45 < standing_height() < 0.48  # REFERENCE: body ≈ 0.46 m standing
    body = BodyPose(0.0, 0.0, 0.0, standing_height())
    ys = np.arange(-0.7, 0.4, 0.005)
    pts = np.column_stack([np.full_like(ys, 0.55), ys, np.full_like(ys, 0.24)])  # tread-1 push height
    ok = ys[reach_margin("fr", body, pts, CFG) >= CFG.min_reach_margin_rad]
    travel = ok.max() - ok.min()
    print(f"fr lateral travel at push height from a still body: {travel:.3f} m")
    assert 0.25 < travel < 0.45  # REFERENCE: ≈ 0.3 m


def test_reach_table_agrees_with_exact_ik() -> None:
    table = ReachTable("fl", CFG)
    body = BodyPose(0.2, -0.1, 0.3, 0.46)
    pts = body.to_odom(np.random.default_rng(1).uniform([-0.1, -0.6, -0.7], [0.9, 0.7, 0.3], (4000, 3)))
    exact = reach_margin("fl", body, pts, CFG) >= CFG.min_reach_margin_rad
    agree = (table.ok(body, pts) == exact).mean()
    assert agree > 0.97, agree


def test_unreachable_push_is_rejected_with_reason() -> None:
    w = world_from_scene(_scene())
    prim = straight_primitive(w, 1, PushDirection.LEFT, 1)
    far = BodyPose(-0.5, 0.0, 0.0, standing_height())
    with pytest.raises(UnreachableError) as e:
        reachable_segment(prim, "fr", far, CFG)
    assert "outside the fr leg's workspace" in e.value.reason
    with pytest.raises(UnreachableError, match="no front leg"):
        select_leg(prim, far, CFG)


@pytest.mark.parametrize(("direction", "leg"), [(PushDirection.LEFT, "fr"), (PushDirection.RIGHT, "fl")])
def test_leg_choice_follows_push_direction(direction: PushDirection, leg: str) -> None:
    w = world_from_scene(_scene(lateral=0.0))
    prim = straight_primitive(w, 1, direction, 1)
    seg = choose_stance(prim, w.staircase, CFG, foothold_free=w.foothold_free(CFG))
    assert seg.leg == leg
    # from that stance the chosen leg covers the push with the larger margin
    assert select_leg(prim, seg.body, CFG).leg == leg


def test_leg_choice_by_margin_at_a_fixed_stance() -> None:
    w = world_from_scene(_scene(lateral=0.0))
    prim = straight_primitive(w, 1, PushDirection.LEFT, 1)
    p0 = prim.start
    # body well to the right of the contact: only the left leg can reach it
    body = BodyPose(float(p0[0]) - 0.55, float(p0[1]) - 0.30, 0.0, standing_height())
    seg = select_leg(prim, body, CFG)
    assert seg.leg == "fl"
    with pytest.raises(UnreachableError):
        reachable_segment(prim, "fr", body, CFG)


def test_long_primitive_split_into_segments_with_next_body_pose() -> None:
    w = world_from_scene(_scene(lateral=0.30, width=1.6))
    prim = straight_primitive(w, 1, PushDirection.RIGHT, 1)
    assert prim.length_m > 0.6
    seg = choose_stance(prim, w.staircase, CFG, foothold_free=w.foothold_free(CFG))
    covered, n = [seg], 0
    while covered[-1].next_body is not None and n < 10:
        s = covered[-1]
        assert s.length_m <= CFG.max_push_segment_m + 1e-9
        nb = s.next_body
        assert nb is not None
        # the next stance is this one moved along the push by the segment length
        shift = np.array([nb.x - s.body.x, nb.y - s.body.y])
        assert np.allclose(shift, prim.direction_vec[:2] * s.length_m, atol=1e-9)
        covered.append(reachable_segment(prim, s.leg, nb, CFG, d0_m=s.d1_m))
        n += 1
    assert covered[-1].next_body is None
    assert abs(covered[-1].d1_m - prim.length_m) < 1e-9
    assert len(covered) >= 3
    for a, b in itertools.pairwise(covered):
        assert b.d0_m == a.d1_m
    print(f"primitive {prim.length_m:.2f} m → {len(covered)} segments {[round(s.length_m, 3) for s in covered]}")


def test_rest_foot_touches_flat_ground() -> None:
    body = BodyPose(0.0, 0.0, 0.3, standing_height())
    for leg in FRONT_LEGS:
        assert abs(rest_foot(leg, body)[2] - FOOT_RADIUS_M) < 1e-12
