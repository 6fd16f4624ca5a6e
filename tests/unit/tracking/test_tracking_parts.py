"""Parts of the tracker: predictors, object filter, association gate, ICP merge, visibility, config."""

from __future__ import annotations

import math

import numpy as np
import pytest
from tracking_scenes import CAMERA, STAIRS, box_at, detect, foot_at, primitive, sensor_pose, world

from pedipush.config import ConfigError, load_config
from pedipush.perception.boxes import stair_aligned_box
from pedipush.perception.primitives import movable_primitives, primitive_tracer
from pedipush.perception.settings import PerceptionConfig
from pedipush.tracking.association import GateTarget, associate
from pedipush.tracking.detection import Detection
from pedipush.tracking.object_filter import ObjectFilter
from pedipush.tracking.predictors import OpenLoopPredictor, ProprioceptivePredictor
from pedipush.tracking.registration import merge_cloud, voxel_cap
from pedipush.tracking.settings import TrackingConfig
from pedipush.tracking.tracker import Tracker
from pedipush.world import Movability, OrientedBox, PrimitiveEnd, PushDirection


def test_proprioceptive_distance_is_monotone_and_ignores_lateral_slip() -> None:
    b = box_at(0.0)
    prim = primitive(b, PushDirection.RIGHT, 0.3, PrimitiveEnd.COLLISION)
    p = ProprioceptivePredictor(0.036)
    s = p.begin(b, prim)
    s = p.contact(s, foot_at(prim, 0.10, lateral_m=0.05))
    assert s.distance_m == pytest.approx(0.10)
    s = p.contact(s, foot_at(prim, 0.04))  # slipped back
    assert s.distance_m == pytest.approx(0.10)
    s = p.contact(s, foot_at(prim, 0.50))  # a collision-ended primitive cannot be overshot
    assert s.distance_m == pytest.approx(prim.length_m)
    s = p.end(s)
    assert s.ended and not s.in_contact and s.distance_m == pytest.approx(0.3)
    assert np.allclose(s.box().center, b.center + prim.direction_vec * 0.3)


def test_open_loop_ignores_contact_and_predicts_the_end() -> None:
    b = box_at(0.0)
    prim = primitive(b, PushDirection.LEFT, 0.4)
    p = OpenLoopPredictor()
    s = p.contact(p.begin(b, prim), foot_at(prim, 0.1))
    assert s.distance_m == 0.0
    assert np.allclose(p.end(s).box().center, prim.end_box.center)


def test_filter_widens_after_push_and_shrinks_on_confirmation() -> None:
    f = ObjectFilter([0.1, 0.0], 0.03, 0.02, 0.002, 0.3)
    s0 = f.sigma_m
    for _ in range(30):  # 30 contact ticks of 1 cm
        f.predict([0.0, -0.01], sigma_m=0.0)
    assert f.sigma_m == pytest.approx(s0)
    f.push_noise(0.3)
    assert f.mean == pytest.approx([0.1, -0.3]) and f.sigma_m > 2.5 * s0
    wide = f.sigma_m
    f.update([0.1, -0.25])
    assert f.sigma_m < 0.3 * wide and f.mean[1] == pytest.approx(-0.25, abs=0.005)


def test_gate_matches_a_low_iou_detection_only_for_a_pending_prediction() -> None:
    pred, seen = box_at(-0.3), box_at(-0.12)  # no overlap: 0.18 m apart, boxes 0.2 m wide
    xy = [STAIRS.to_stair(seen.center)[0, :2]]
    no_gate = associate([pred], [seen], 0.2)
    assert no_gate.pairs == () and no_gate.unmatched_detections == (0,)
    wide = GateTarget(STAIRS.to_stair(pred.center)[0, :2], np.eye(2) * 0.1**2)
    assert associate([pred], [seen], 0.2, [wide], xy).pairs == ((0, 0, "gate"),)
    tight = GateTarget(wide.mean, np.eye(2) * 0.03**2)
    assert associate([pred], [seen], 0.2, [tight], xy).pairs == ()
    assert associate([pred], [seen], 0.2, [None], xy).pairs == ()


def test_a_face_inside_the_full_box_matches_by_containment() -> None:
    full = box_at(0.0)
    face = OrientedBox(full.center - np.array([0.09, 0.0, 0.0]), np.array([0.02, 0.2, 0.2]), 0.0)
    assert associate([face], [full], 0.2).pairs == ()
    assert associate([face], [full], 0.2, containment_threshold=0.7).pairs == ((0, 0, "containment"),)
    # an IoU pair wins over a containment pair for the same target
    a = associate([face], [full, face.translated([0.005, 0, 0])], 0.2, containment_threshold=0.7)
    assert a.pairs == ((0, 1, "iou"),) and a.unmatched_detections == (0,)


def test_iou_assignment_is_optimal_not_greedy() -> None:
    t = [box_at(0.0), box_at(0.22)]
    d = [box_at(0.11), box_at(0.25)]  # greedy would give d0 to t0 or t1 ambiguously
    a = associate(t, d, 0.05)
    assert sorted(a.pairs) == [(0, 0, "iou"), (1, 1, "iou")]


def test_icp_corrects_a_seed_error_and_rejects_an_unrelated_cloud() -> None:
    cfg = TrackingConfig()
    pose = sensor_pose()
    b0, b1 = box_at(0.0), box_at(-0.2)
    model = detect(b0, pose, seed=1).points
    new = detect(b1, pose, seed=2).points
    seed = b1.center - b0.center + np.array([0.02, 0.0, 0.0])  # 2 cm off along the climb
    r = merge_cloud(model, new, seed, cfg)
    assert r.accepted and r.correction[0] == pytest.approx(-0.02, abs=0.008)
    assert np.linalg.norm(stair_aligned_box(r.cloud, STAIRS)[0].center - b1.center) < 0.01
    assert len(r.cloud) <= cfg.cloud_max_points
    junk = np.random.default_rng(0).uniform(-0.3, 0.3, (1500, 3)) + b1.center
    bad = merge_cloud(model, junk, b1.center - b0.center, cfg)
    assert not bad.accepted and len(bad.cloud) > 0


def test_voxel_cap_bounds_the_cloud() -> None:
    pts = np.random.default_rng(1).uniform(0, 1, (20000, 3))
    assert len(voxel_cap(pts, 0.01, 3000)) == 3000
    assert len(voxel_cap(pts, 0.25, 3000)) <= 5**3  # a grid anchored at the min bound


def test_stair_box_snaps_to_the_tread_and_locks_yaw() -> None:
    b = box_at(0.1)
    pts = detect(b, sensor_pose()).points
    pts = pts[pts[:, 2] > b.bottom_z + 0.03]  # the lowest 3 cm are never seen
    box = stair_aligned_box(pts, STAIRS)[0]
    assert box.yaw == STAIRS.yaw and box.bottom_z == pytest.approx(STAIRS.tread_height(1))
    assert np.allclose(box.center, b.center, atol=0.01) and np.allclose(box.size, b.size, atol=0.015)


def test_visibility_frustum_and_range() -> None:
    pose = sensor_pose()
    assert CAMERA.box_visible(box_at(0.0), pose, whole=True)
    assert not CAMERA.box_visible(box_at(0.0), sensor_pose(yaw=math.pi))
    far = box_at(0.0, x_stair=STAIRS.run_m * 12)  # ~4.3 m ahead: beyond the range limit
    assert not CAMERA.box_visible(far, pose)
    assert not CAMERA.box_visible(box_at(-0.45), sensor_pose(0.75))  # outside the hfov
    body = CAMERA.body_pose(pose)
    assert np.allclose(body[:3, 3], [0.3, 0.0, 0.46])


def test_static_objects_cannot_be_pushed_and_signals_need_a_push() -> None:
    w = world()
    tr = Tracker(w, TrackingConfig(), CAMERA)
    tr.update([detect(box_at(0.0), sensor_pose())], 0.0, sensor_pose())
    (obj,) = w.objects()
    with pytest.raises(ValueError, match="no push in progress"):
        tr.contact(obj.id, [0.0, 0.0, 0.0])
    prim = primitive(obj.box, PushDirection.LEFT, 0.3)
    tr.begin_push(obj.id, prim)
    tr.contact(obj.id, foot_at(prim, 0.05))
    tr.mark_static(obj.id, "stalled in contact for 5 s")
    got = w.get(obj.id)
    assert got.movability is Movability.STATIC and got.primitives == ()
    assert got.predicted_box is not None
    assert got.predicted_box.center[1] == pytest.approx(obj.box.center[1] + 0.05)
    with pytest.raises(ValueError, match="static"):
        tr.begin_push(obj.id, prim)


def test_config_section() -> None:
    cfg = load_config(overrides=["tracking.predictor=open_loop"])
    assert cfg.tracking.predictor == "open_loop"
    with pytest.raises(ConfigError, match=r"tracking\.predictor"):
        load_config(overrides=["tracking.predictor=magic"])
    with pytest.raises(ConfigError, match="unknown key"):
        load_config(overrides=["tracking.nope=1"])


def test_primitives_follow_the_model_box_not_a_partial_view() -> None:
    """A later view showing only a strip of the object leaves the model's box whole (merged faces);
    its primitives must start from that box. The view's own primitives start from the strip: their
    push face lies inside the object and the strip's offset reads as distance already pushed."""
    cfg = PerceptionConfig()
    full = box_at(0.0, size=np.array([0.2, 0.3, 0.2]))
    cam = sensor_pose()

    def view(points: np.ndarray) -> Detection:
        box = stair_aligned_box(points, STAIRS)[0]
        return Detection(box, points, primitives=movable_primitives(box, STAIRS, 1, [], cfg, cam[:3, 3]))

    first = detect(full, cam)
    strip_pts = first.points[STAIRS.to_stair(first.points)[:, 1] < -0.10]  # the right 5 cm
    ends = {}
    for tracer in (None, primitive_tracer(cfg)):
        w = world()
        tracker = Tracker(w, primitives=tracer)
        tracker.update([view(first.points)], 0.0, cam)
        (oid,) = [o.id for o in w.objects()]
        tracker.update([view(strip_pts)], 0.1, cam)
        obj = w.get(oid)
        assert obj.box.size[1] > 0.27  # the model keeps the whole width
        prim = obj.primitive(PushDirection.LEFT)
        assert prim is not None
        ends[tracer is None] = float(np.abs(prim.path[0].center - obj.box.center).max())
    assert ends[False] <= 0.01  # traced from the model's box
    assert ends[True] > 0.05  # the view's primitive: the strip's centre, 10+ cm off
