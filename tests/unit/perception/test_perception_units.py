"""Perception pieces on synthetic clouds: bad input, stair fit, labels, boxes, legs, primitives."""

from __future__ import annotations

import math

import numpy as np
import pytest
from synthetic_stairs import box_on, cloud, staircase

from hal.types import PointCloudFrame
from pedipush.perception.boxes import stair_aligned_box
from pedipush.perception.clutter import behind_wall, robot_distance, segment_clutter
from pedipush.perception.pipeline import Perception
from pedipush.perception.primitives import hidden_side_slack, movable_primitives
from pedipush.perception.settings import PerceptionConfig
from pedipush.perception.stairs.labels import PointLabel
from pedipush.tracking.detection import detections_from_clusters
from pedipush.tracking.tracker import Tracker
from pedipush.world import Movability, OrientedBox, PrimitiveEnd, PushDirection, WorldModel

CFG = PerceptionConfig()


@pytest.mark.parametrize(
    "points",
    [np.zeros((0, 3)), np.full((500, 3), np.nan), np.random.default_rng(0).uniform(-1, 1, (3000, 3))],
)
def test_bad_input_gives_empty_result_with_warning(points: np.ndarray) -> None:
    res = Perception().process(PointCloudFrame(0.0, points, np.eye(4)))
    assert res.staircase is None and res.clusters == () and res.warnings
    assert len(res.labels) == len(points)


def test_flat_ground_is_no_staircase() -> None:
    rng = np.random.default_rng(1)
    pts = np.column_stack([rng.uniform(0.5, 3, 20000), rng.uniform(-1, 1, 20000), rng.normal(0, 0.003, 20000)])
    res = Perception().process(PointCloudFrame(0.0, pts, np.eye(4)))
    assert res.staircase is None and any("no staircase" in w for w in res.warnings)


@pytest.mark.parametrize("yaw", [-0.5, 0.0, 0.3, 2.0])
def test_stair_fit_on_synthetic_planes(yaw: float) -> None:
    st = staircase(yaw=yaw, walls=(True, False))
    res = Perception().process(cloud(st))
    est = res.staircase
    assert est is not None
    print(
        f"yaw {yaw:+.2f}: rise {est.rise_m:.4f} run {est.run_m:.4f} width {est.width_m:.3f} "
        f"yaw err {math.degrees(est.yaw - yaw):+.3f}° sides {est.sides}"
    )
    assert abs(est.rise_m - st.rise_m) < 0.01 and abs(est.run_m - st.run_m) < 0.01
    assert abs(math.degrees(math.remainder(est.yaw - yaw, 2 * math.pi))) < 1.0
    assert abs(est.width_m - st.width_m) < 0.05
    assert est.sides == "wall_left"
    assert np.linalg.norm(est.origin[:2] - st.origin[:2]) < 0.03


def test_labels_match_the_true_surfaces() -> None:
    st = staircase()
    frame = cloud(st, noise_m=0.003)
    res = Perception().process(frame)
    sp = st.to_stair(frame.points)
    lab = res.labels
    on_tread = (
        np.isclose(sp[:, 2] % st.rise_m, 0, atol=0.004)
        & (sp[:, 2] > 0.05)
        & (np.abs(sp[:, 0] / st.run_m % 1 - 0.5) < 0.35)
    )
    ground = np.abs(sp[:, 2]) < 0.004
    assert (lab[on_tread] == PointLabel.TREAD).mean() > 0.97
    assert (lab[ground] == PointLabel.GROUND).mean() > 0.97
    assert (lab == PointLabel.OTHER).mean() < 0.01


def test_fusion_keeps_the_estimate_and_counts_steps() -> None:
    st = staircase()
    per = Perception(PerceptionConfig(stair_detect_every=1))  # a fit on every frame: fusion itself
    errs = []
    for seed in range(4):
        res = per.process(cloud(st, noise_m=0.006, seed=seed))
        assert res.staircase is not None
        errs.append(abs(res.staircase.run_m - st.run_m))
    assert per.estimator.frames == 4 and errs[-1] < 0.01
    assert res.staircase is not None and res.staircase.steps_seen >= 3


def test_box_is_stair_aligned_and_sits_on_its_tread() -> None:
    st = staircase(yaw=0.4)
    true = box_on(st, 2, 0.2, (0.2, 0.3, 0.15))
    # the synthetic cloud is random samples of every face, not a camera image (no pixel rows,
    # hidden faces included): the veil filter, which relies on pixel rows, is for camera frames
    res = Perception(PerceptionConfig(veil_filter=False)).process(cloud(st, (true,)))
    assert len(res.clusters) == 1
    c = res.clusters[0]
    assert c.step_index == 2 and abs(c.box.yaw - res.staircase.yaw) < 1e-9  # type: ignore[union-attr]
    assert abs(c.box.bottom_z - st.tread_height(2)) < 0.01
    assert np.linalg.norm(c.box.center - true.center) < 0.03
    assert np.allclose(c.box.size, true.size, atol=0.03)


def test_big_cluster_is_static_at_once() -> None:
    st = staircase(width=1.6)
    res = Perception().process(cloud(st, (box_on(st, 1, 0.0, (0.25, 0.9, 0.3)),)))
    assert len(res.clusters) == 1 and res.clusters[0].static and "larger" in res.clusters[0].reason
    world = WorldModel()
    Tracker(world).observe(res.staircase, res.ground_z, detections_from_clusters(res.clusters), res.stamp_s)
    objs = list(world.objects())
    assert objs[0].movability is Movability.STATIC and objs[0].primitives == ()


def test_robot_points_are_never_objects() -> None:
    st = staircase()
    leg_top = st.to_odom([[-0.25, 0.1, 0.5]])[0]
    leg_foot = st.to_odom([[-0.2, 0.1, 0.05]])[0]
    t = np.linspace(0, 1, 400)[:, None]
    rng = np.random.default_rng(3)
    leg = leg_top + t * (leg_foot - leg_top) + rng.normal(0, 0.02, (400, 3))
    frame = cloud(st)
    frame = PointCloudFrame(0.0, np.vstack([frame.points, leg]), frame.sensor_pose)
    assert len(Perception().process(frame).clusters) == 1  # without the robot: the leg is an "object"
    res = Perception().process(frame, robot_points=np.array([[leg_top, leg_foot]]))
    assert res.clusters == () and res.stats.robot_points > 0
    d = robot_distance(leg, np.array([leg_top, leg_foot]))  # (K, 3) points form works too
    assert d.shape == (400,)


def test_primitives_open_edge_wall_and_blocker() -> None:
    st = staircase(walls=(True, False), width=1.4)
    box = box_on(st, 1, 0.0, (0.2, 0.2, 0.2))
    prims = {p.direction: p for p in movable_primitives(box, st, 1, (), CFG)}
    left, right = prims[PushDirection.LEFT], prims[PushDirection.RIGHT]
    # left: walled → stops touching the wall; right: open → stops at the edge
    ly = st.to_stair([left.end_box.center])[0][1] + 0.1
    ry = st.to_stair([right.end_box.center])[0][1] - 0.1
    assert left.end_reason is PrimitiveEnd.COLLISION and 0.69 <= ly <= 0.70 + 1e-6
    assert right.end_reason is PrimitiveEnd.EDGE and -0.70 - 1e-6 <= ry <= -0.69
    # start is the centre of the face opposite to the motion
    expect = st.to_stair([box.center])[0][:2] + np.array([0.0, -0.1])
    assert np.allclose(st.to_stair([left.start])[0][:2], expect)
    assert len(left.path) == round(0.6 / CFG.primitive_step_m) + 1
    blocker = box_on(st, 1, -0.4, (0.15, 0.1, 0.1))
    blocked = {p.direction: p for p in movable_primitives(box, st, 1, (blocker,), CFG)}[PushDirection.RIGHT]
    face = st.to_stair([blocked.end_box.center])[0][1] - 0.1
    assert blocked.end_reason is PrimitiveEnd.COLLISION
    clear = CFG.primitive_clearance_m  # stops before the blocker's face at -0.35 (+ clearance)
    assert -0.35 + clear - 1e-6 <= face <= -0.34 + clear
    other_tread = box_on(st, 2, -0.4, (0.15, 0.1, 0.1))  # not in the box's lane
    free = {p.direction: p for p in movable_primitives(box, st, 1, (other_tread,), CFG)}[PushDirection.RIGHT]
    assert free.end_reason is PrimitiveEnd.EDGE


def test_hidden_face_widens_the_blockers_margin() -> None:
    """A face turned away from the camera may hide the object's real extent behind the
    silhouette: the push stops that much earlier; faces the camera sees get no slack."""
    st = staircase(walls=(False, False), width=1.4)
    box = box_on(st, 1, 0.35, (0.2, 0.2, 0.2))  # faces y = 0.25 / 0.45, pushed right
    blocker = box_on(st, 1, 0.0, (0.2, 0.2, 0.1))  # faces y = ±0.1
    cap = CFG.primitive_hidden_slack_max_m
    cam_mid = st.to_odom([[-1.2, 0.18, 0.5]])[0]  # between them: both meeting faces are seen
    cam_right = st.to_odom([[-1.2, -0.6, 0.5]])[0]  # the blocker's +y face is hidden
    assert hidden_side_slack(blocker, st, cam_mid, cap)[1] == 0.0
    assert hidden_side_slack(box, st, cam_mid, cap)[0] == 0.0
    lo, hi = hidden_side_slack(blocker, st, cam_right, cap)
    assert lo == 0.0 and hi == pytest.approx(min(0.2 * (0.1 + 0.6) / 1.2, cap))  # depth·Δy / Δx
    assert hidden_side_slack(box, st, cam_right, cap)[0] == 0.0

    def stop(cam: np.ndarray | None) -> float:
        prims = {p.direction: p for p in movable_primitives(box, st, 1, (blocker,), CFG, cam)}
        p = prims[PushDirection.RIGHT]
        assert p.end_reason is PrimitiveEnd.COLLISION
        return float(st.to_stair([p.end_box.center])[0][1] - 0.1)  # the pushed box's leading face

    seen, hidden = stop(cam_mid), stop(cam_right)
    assert seen == pytest.approx(stop(None), abs=1e-9)
    assert 0.1 + CFG.primitive_clearance_m - 1e-6 <= seen <= 0.11 + CFG.primitive_clearance_m
    margin = CFG.primitive_clearance_m + hi
    assert 0.1 + margin - 1e-6 <= hidden <= 0.11 + margin


def test_stair_aligned_box_without_stair_uses_ground() -> None:
    rng = np.random.default_rng(0)
    pts = rng.uniform([1, 0, 0.0], [1.2, 0.3, 0.25], (500, 3))
    box, k, gap = stair_aligned_box(pts, None, 0.0)
    assert k == 0 and abs(box.bottom_z) < 1e-9 and abs(gap) < 0.01 and box.yaw == 0.0


def test_segment_clutter_rejects_tiny_clusters() -> None:
    rng = np.random.default_rng(0)
    flat = rng.uniform([1.0, 0.0, 0.0], [1.2, 0.2, 0.02], (2000, 3))  # 2 cm tall: flat noise
    speck = rng.uniform([2.0, 0.0, 0.0], [2.04, 0.04, 0.04], (300, 3))  # a few voxels only
    clusters, stats = segment_clutter(np.vstack([flat, speck]), None, 0.0, None, CFG)
    assert clusters == [] and stats.tiny_clusters == 2
    real = rng.uniform([1.0, 0.0, 0.0], [1.2, 0.2, 0.15], (4000, 3))
    clusters, _ = segment_clutter(np.vstack([flat + np.array([0.0, 1.0, 0.0]), real]), None, 0.0, None, CFG)
    assert len(clusters) == 1


def test_cluster_behind_a_wall_is_not_an_object() -> None:
    """Depth noise on a wall seen at a grazing angle leaves a sliver just past its plane: the
    sliver is a wall remnant; a box pressed against the wall is an object."""
    st = staircase(yaw=0.0, walls=(True, False), width=1.1)
    sliver = OrientedBox(st.to_odom([[0.15, 0.57, 0.4]])[0], np.array([0.29, 0.04, 0.48]), st.yaw)
    pressed = box_on(st, 1, 0.55 - 0.085, (0.17, 0.17, 0.19))
    assert behind_wall(sliver, st, 1)
    corner = OrientedBox(st.to_odom([[0.15, 0.53, 0.2]])[0], np.array([0.25, 0.035, 0.05]), st.yaw)
    assert behind_wall(corner, st, 1)  # a sliver in the wall-tread corner
    assert not behind_wall(pressed, st, 1)
    assert not behind_wall(sliver, staircase(yaw=0.0, width=1.1), 1)  # an open side has no wall


def test_a_wall_slab_is_never_an_object() -> None:
    """A cluster 3.6 cm thin, 1.1 m along the stairs and 0.85 m tall (gen-200-0011: a wall the
    estimate did not know yet) is a piece of a wall, walls known or not; a thin cluster one tread
    deep (an object's side face) on an open side is not."""
    st = staircase(yaw=0.0, width=1.1)
    slab = OrientedBox(st.to_odom([[0.4, 0.57, 0.5]])[0], np.array([1.126, 0.036, 0.848]), st.yaw)
    assert behind_wall(slab, st, 1) and behind_wall(slab, None, 0)
    face = OrientedBox(st.to_odom([[0.15, 0.3, 0.3]])[0], np.array([0.29, 0.04, 0.2]), st.yaw)
    assert not behind_wall(face, st, 1)


def test_wall_points_left_by_the_labeller_do_not_join_an_object_at_the_wall() -> None:
    """A can pressed against the left wall, with a strip of the wall's own points above it (the
    wall plane estimate 2 cm off in this frame): the object keeps its own height."""
    st = staircase(yaw=0.0, walls=(True, False), width=1.1)
    rng = np.random.default_rng(1)
    c = st.to_odom([[0.15, 0.55 - 0.085, st.rise_m]])[0]
    ang = rng.uniform(0, 2 * np.pi, 3000)
    can = np.column_stack(
        [c[0] + 0.085 * np.cos(ang), c[1] + 0.085 * np.sin(ang), rng.uniform(c[2], c[2] + 0.19, 3000)]
    )
    wall = st.to_odom(
        np.column_stack(
            [rng.uniform(0.0, 0.3, 3000), rng.uniform(0.54, 0.56, 3000), rng.uniform(st.rise_m, st.rise_m + 0.45, 3000)]
        )
    )
    clusters, _ = segment_clutter(np.vstack([can, wall]), st, 0.0, None, CFG)
    assert len(clusters) == 1
    assert abs(clusters[0].box.size[2] - 0.19) < 0.02 and clusters[0].box.size[1] < 0.2
