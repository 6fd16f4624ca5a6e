"""Scripted push sequences (no physics): hidden partial pushes, foot slip, two objects."""

from __future__ import annotations

import numpy as np
import pytest
from tracking_scenes import CAMERA, STAIRS, box_at, detect, foot_at, primitive, sensor_pose, world

from pedipush.perception.boxes import stair_aligned_box
from pedipush.tracking.detection import Detection
from pedipush.tracking.settings import TrackingConfig
from pedipush.tracking.tracker import Tracker
from pedipush.world import ObjectStatus, OrientedBox, PrimitiveEnd, PushDirection

LENGTH = 0.45  # tread 1 is 1.1 m wide: a 0.2 m box at the centre reaches the open edge after 0.45 m


def _run(predictor: str, fraction: float, slip: bool = False) -> dict[str, float]:
    w = world()
    tr = Tracker(w, TrackingConfig(predictor=predictor), CAMERA)
    pose = sensor_pose()
    b0 = box_at(0.0)
    for k in range(3):
        tr.update([detect(b0, pose, seed=k)], 0.1 * k, pose)
    (obj,) = w.objects()
    prim = primitive(b0, PushDirection.RIGHT, LENGTH)
    tr.begin_push(obj.id, prim)
    start = w.get(obj.id).box  # the tracked (visual) box the prediction starts from
    pushed = fraction * prim.length_m
    rng = np.random.default_rng(5)
    t = 0.3
    for i in range(31):
        d = pushed * i / 30
        if fraction > 0:
            if slip:  # the foot slides sideways/up on the face and slips back now and then
                back = 0.05 if i % 7 == 3 else 0.0
                foot = foot_at(prim, d - back, lateral_m=rng.uniform(-0.04, 0.04), vertical_m=rng.uniform(-0.02, 0.02))
            else:
                foot = foot_at(prim, d)
            tr.contact(obj.id, foot)
        t += 0.05
        tr.update([], t, pose)  # hidden by the leg: no detection of it at all
    tr.end_push(obj.id)
    pred = w.get(obj.id).predicted_box
    assert pred is not None and w.get(obj.id).status is ObjectStatus.PREDICTED
    truth = b0.translated(prim.direction_vec * pushed)
    rep = tr.update([detect(truth, pose, seed=99)], t + 0.1, pose)
    after = w.objects()
    return {
        "pred_err": float(np.linalg.norm(pred.center - truth.center)),
        # predicted minus true displacement: free of the visual error of the start box
        "disp_err": float(np.linalg.norm((pred.center - start.center) - (truth.center - b0.center))),
        "recorded": tr.prediction_errors.get(obj.id, [float("nan")])[-1],
        "kept": float(len(after) == 1 and after[0].id == obj.id and any(m == obj.id for m, _ in rep.matched)),
        "how": next((h for m, h in rep.matched if m == obj.id), "none"),
        "final_err": float(np.linalg.norm(w.get(obj.id).box.center - truth.center)),
        "remainder": (1 - fraction) * prim.length_m,
        "pushed": pushed,
        "start_err": float(np.linalg.norm(start.center - b0.center)),
        # where the push starts along the primitive (the tracked box a hair past its start: > 0)
        "start_m": max(0.0, float(np.dot(start.center - prim.path[0].center, prim.direction_vec))),
    }


@pytest.mark.parametrize("fraction", [1.0, 0.6, 0.3, 0.0])
def test_proprioceptive_keeps_id_and_predicts_within_3cm(fraction: float) -> None:
    r = _run("proprioceptive", fraction)
    print(f"\nproprioceptive {fraction:.0%}: prediction error {r['recorded']:.4f} m, final {r['final_err']:.4f} m")
    assert r["kept"] == 1.0 and r["how"] == "iou"
    assert r["recorded"] <= 0.03
    assert r["final_err"] <= 0.03


@pytest.mark.parametrize("fraction", [1.0, 0.6, 0.3, 0.0])
def test_open_loop_error_is_the_unpushed_remainder(fraction: float) -> None:
    op = _run("open_loop", fraction)
    pr = _run("proprioceptive", fraction)
    diff = op["pred_err"] - pr["pred_err"]
    print(
        f"\nopen loop {fraction:.0%}: error {op['pred_err']:.3f} m (recorded {op['recorded']:.3f}), "
        f"proprioceptive {pr['pred_err']:.3f} m, remainder {op['remainder']:.3f} m"
    )
    # open loop predicts the primitive's end: the remainder, less where the push started along it
    assert op["disp_err"] == pytest.approx(abs(op["remainder"] - op["start_m"]), abs=1e-9)
    # the foot's path: the whole push, less what the tracked box already stood along it
    assert pr["disp_err"] == pytest.approx(min(pr["start_m"], pr["pushed"]), abs=1e-9)
    # measured against the truth, both errors also carry the start box's visual error e:
    # |diff − remainder| ≤ 2e
    e = op["start_err"] + pr["start_err"]
    assert op["pred_err"] == pytest.approx(op["remainder"], abs=op["start_err"] + 1e-9)
    assert diff == pytest.approx(op["remainder"], abs=e + 1e-9)
    if op["kept"]:  # the widened gate may re-associate it; then the recorded error is the same
        assert op["recorded"] == pytest.approx(op["remainder"], abs=0.02)


def test_foot_slip_is_rejected() -> None:
    r = _run("proprioceptive", 0.6, slip=True)
    print(f"\nslip: prediction error {r['recorded']:.4f} m")
    assert r["kept"] == 1.0 and r["recorded"] <= 0.03


def test_two_objects_side_by_side_keep_their_ids() -> None:
    w = world()
    tr = Tracker(w, TrackingConfig(), CAMERA)
    pose = sensor_pose()
    a0, b0 = box_at(0.25), box_at(-0.2)
    for k in range(2):
        tr.update([detect(a0, pose, seed=k), detect(b0, pose, seed=10 + k)], 0.1 * k, pose)
    objs = {round(float(o.box.center[1]), 1): o.id for o in w.objects()}
    ida, idb = objs[0.2] if 0.2 in objs else objs[0.3], objs[-0.2]
    # push A right toward B: its primitive stops where it would touch B (0.25 m)
    prim = primitive(a0, PushDirection.RIGHT, 0.25, PrimitiveEnd.COLLISION)
    tr.begin_push(ida, prim)
    for i in range(16):
        tr.contact(ida, foot_at(prim, 0.15 * i / 15))
        tr.update([detect(b0, pose, seed=20 + i)], 0.3 + 0.05 * i, pose)  # B stays visible
    tr.end_push(ida)
    a1 = a0.translated(prim.direction_vec * 0.15)
    rep = tr.update([detect(b0, pose, seed=50), detect(a1, pose, seed=51)], 2.0, pose)
    assert len(w.objects()) == 2
    assert {(ida, "iou"), (idb, "iou")} <= set(rep.matched)
    assert np.linalg.norm(w.get(ida).box.center - a1.center) <= 0.03
    assert np.linalg.norm(w.get(idb).box.center - b0.center) <= 0.03
    assert tr.prediction_errors[ida][-1] <= 0.03 and idb not in tr.prediction_errors


@pytest.mark.parametrize("gate", [True, False])
def test_open_loop_partial_push_is_found_only_through_the_gate(gate: bool) -> None:
    w = world()
    tr = Tracker(w, TrackingConfig(predictor="open_loop", gate_enabled=gate), CAMERA)
    pose = sensor_pose()
    b0 = box_at(0.0)
    tr.update([detect(b0, pose, seed=1)], 0.0, pose)
    (obj,) = w.objects()
    prim = primitive(b0, PushDirection.RIGHT, LENGTH)
    tr.begin_push(obj.id, prim)
    tr.contact(obj.id, foot_at(prim, 0.1))
    tr.end_push(obj.id)  # predicted at the end (0.45 m); the box really moved 0.1 m
    rep = tr.update([detect(b0.translated(prim.direction_vec * 0.1), pose, seed=2)], 1.0, pose)
    if gate:  # IoU with the predicted box is 0: the widened filter gate re-associates it
        assert rep.matched == ((obj.id, "gate"),) and rep.created == ()
        assert tr.prediction_errors[obj.id][-1] == pytest.approx(0.35, abs=0.02)
    else:  # the method's IoU-only association: identity lost, a new object appears
        assert rep.matched == () and len(rep.created) == 1


def test_box_does_not_inflate_over_many_merges() -> None:
    """Replaced-not-stacked merging: 60 re-observations with pushes back and forth."""
    w = world()
    tr = Tracker(w, TrackingConfig(), CAMERA)
    pose = sensor_pose()
    rng = np.random.default_rng(9)
    home = box_at(0.0)
    tr.update([detect(home, pose, seed=0)], 0.0, pose)
    (obj,) = w.objects()
    for k in range(1, 61):
        if k % 10 == 0:
            direction = PushDirection.RIGHT if (k // 10) % 2 else PushDirection.LEFT
            prim = primitive(w.get(obj.id).box, direction, 0.2)
            tr.begin_push(obj.id, prim)
            for i in range(11):
                tr.contact(obj.id, foot_at(prim, 0.1 * i / 10))
            tr.end_push(obj.id)
            home = home.translated(prim.direction_vec * 0.1)
        seen = home.translated(np.append(rng.normal(0, 0.002, 2), 0.0))
        tr.update([detect(seen, pose, seed=k)], 0.1 * k, pose)
    got = w.get(obj.id).box
    print(
        f"\nafter 60 merges: size {np.round(got.size, 3)}, centre error "
        f"{np.linalg.norm(got.center - home.center):.3f} m"
    )
    assert len(w.objects()) == 1
    assert np.abs(got.size - home.size).max() < 0.02
    assert np.linalg.norm(got.center - home.center) < 0.02


def test_a_pushed_object_does_not_grow_with_a_wall_behind_it() -> None:
    """Pushed against a wall, the view's cluster takes wall points above the object: the view is
    cut to the height seen before the push, so the model neither grows nor rises."""
    w = world()
    tr = Tracker(w, TrackingConfig(), CAMERA)
    pose = sensor_pose()
    b0 = box_at(0.0)
    tr.update([detect(b0, pose, seed=1)], 0.0, pose)
    (obj,) = w.objects()
    h0 = float(obj.box.size[2])
    prim = primitive(b0, PushDirection.LEFT, 0.2)
    tr.begin_push(obj.id, prim)
    for d in np.linspace(0.02, 0.2, 10):
        tr.contact(obj.id, foot_at(prim, float(d)))
    tr.end_push(obj.id)
    moved = b0.translated(prim.direction_vec * 0.2)
    view = detect(moved, pose, seed=2)
    # a wall face just beyond the object, 0.4 m of it above the object's top, joins the cluster
    rng = np.random.default_rng(3)
    beyond = moved.center + prim.direction_vec * (moved.size[1] / 2 + 0.01)
    along = np.cross(np.array([0.0, 0.0, 1.0]), prim.direction_vec)
    wall = beyond + rng.uniform(-0.15, 0.15, (600, 1)) * along
    wall[:, 2] = rng.uniform(moved.bottom_z, moved.bottom_z + h0 + 0.4, 600)
    pts = np.vstack([view.points, wall])
    grown = Detection(stair_aligned_box(pts, STAIRS)[0], pts)
    assert grown.box.size[2] > h0 + 0.3  # the cluster as perception would hand it over
    tr.update([grown], 1.0, pose)
    box = w.get(obj.id).box
    assert box.size[2] < h0 + 0.05 and abs(box.center[2] - b0.center[2]) < 0.03


def _pushed(w: object, tr: Tracker, pose: np.ndarray, b0: object, push_m: float) -> tuple[int, object]:
    """Track ``b0`` from three views, push it right by ``push_m`` (foot contact all the way)."""
    for k in range(3):
        tr.update([detect(b0, pose, seed=k)], 0.1 * k, pose)
    (obj,) = w.objects()  # type: ignore[attr-defined]
    prim = primitive(b0, PushDirection.RIGHT, LENGTH)
    tr.begin_push(obj.id, prim)
    for d in np.linspace(0.02, push_m, 10):
        tr.contact(obj.id, foot_at(prim, float(d)))
    tr.end_push(obj.id)
    return obj.id, b0.translated(prim.direction_vec * push_m)  # type: ignore[attr-defined]


def test_a_pushed_object_seen_in_one_cluster_with_its_neighbour_keeps_its_size() -> None:
    """gen-100-0047: a box pushed against a can the tracker had lost was seen in one cluster with
    it; kept whole, the box's model grew over both (0.21 → 0.51 m) and the can was never found
    again. The view is cut to the pushed box (within 5 cm of its prediction); the can's points
    are a detection of their own: a new object where the can stands."""
    w = world()
    tr = Tracker(w, TrackingConfig(), CAMERA)
    pose = sensor_pose()
    oid, moved = _pushed(w, tr, pose, box_at(0.0), 0.2)
    can = box_at(float(STAIRS.to_stair(moved.center[None, :])[0, 1]) - 0.21)  # 1 cm beside it
    pts = np.vstack([detect(moved, pose, seed=5).points, detect(can, pose, seed=6).points])
    both = Detection(stair_aligned_box(pts, STAIRS)[0], pts)
    assert both.box.size[1] > 0.4  # one cluster, as DBSCAN hands the two over
    tr.update([both], 1.0, pose)
    box = w.get(oid).box
    assert abs(box.size[1] - moved.size[1]) < 0.03 and np.linalg.norm(box.center - moved.center) < 0.03
    others = [o for o in w.objects() if o.id != oid]
    assert len(others) == 1 and np.linalg.norm(others[0].box.center[:2] - can.center[:2]) < 0.03


def _cut(det: Detection, keep: np.ndarray) -> Detection:
    pts = det.points[keep]
    return Detection(stair_aligned_box(pts, STAIRS)[0], pts)


def test_pieces_of_a_pushed_object_seen_apart_join_its_view() -> None:
    """gen-100-0013 / 0023 (development seeds): a pushed hollow frame, turned, was seen from a new
    side as two or three clusters of its bars, 3–8 cm apart; the one its box matched updated it,
    each other piece became an object in the push's way. Now the pieces join the matched view."""
    w = world()
    tr = Tracker(w, TrackingConfig(), CAMERA)
    pose = sensor_pose()
    oid, moved = _pushed(w, tr, pose, box_at(0.0), 0.2)
    full = detect(moved, pose, seed=5)
    lat = STAIRS.to_stair(full.points)[:, 1] - STAIRS.to_stair(moved.center[None, :])[0, 1]
    near, far = _cut(full, lat > 0.0), _cut(full, lat < -0.06)  # a 6 cm gap between the pieces
    rep = tr.update([near, far], 1.0, pose)
    assert not rep.created and [o.id for o in w.objects()] == [oid]
    box = w.get(oid).box
    assert np.linalg.norm(box.center[:2] - moved.center[:2]) < 0.03 and box.size[1] > moved.size[1] - 0.03


def test_a_cluster_beside_an_unpushed_object_is_still_a_new_object() -> None:
    """The joining is for pushed objects only: beside one that has not moved, a cluster 6 cm away
    is a neighbour (objects stand that close on a tread)."""
    w = world()
    tr = Tracker(w, TrackingConfig(), CAMERA)
    pose = sensor_pose()
    for k in range(3):
        tr.update([detect(box_at(0.0), pose, seed=k)], 0.1 * k, pose)
    rep = tr.update(
        [detect(box_at(0.0), pose, seed=4), detect(box_at(-0.16, size=np.array([0.2, 0.12, 0.2])), pose, seed=5)],
        1.0,
        pose,
    )
    assert len(rep.created) == 1 and len(w.objects()) == 2


def test_a_cluster_over_an_unmatched_object_is_that_object() -> None:
    """gen-100-0023: a frame tracked as a 0.14 × 0.34 m box was re-seen as a 0.21 m square 10 cm
    deeper: IoU 0.19, containment 0.34, so unmatched, and the cluster became a second object
    over the first. Objects never interpenetrate: 0.3 of the smaller footprint shared makes it
    the object."""
    w = world()
    tr = Tracker(w, TrackingConfig(), CAMERA)
    pose = sensor_pose()
    model = box_at(-0.08, 0.15, np.array([0.14, 0.34, 0.19]))
    for k in range(3):
        tr.update([detect(model, pose, seed=k)], 0.1 * k, pose)
    (obj,) = w.objects()
    view = box_at(-0.01, 0.26, np.array([0.21, 0.21, 0.19]))
    rep = tr.update([detect(view, pose, seed=6)], 1.0, pose)
    assert not rep.created and (obj.id, "overlap") in rep.matched and [o.id for o in w.objects()] == [obj.id]
    assert w.get(obj.id).box.center[0] > obj.box.center[0] + 0.03  # moved towards the view


def test_a_cluster_over_an_unmatched_object_below_the_overlap_share_is_new() -> None:
    """... and with overlap matching off (``overlap_threshold: null``) the same view is a new object:
    the rule above is what keeps it out."""
    w = world()
    tr = Tracker(w, TrackingConfig(overlap_threshold=None), CAMERA)
    pose = sensor_pose()
    model = box_at(-0.08, 0.15, np.array([0.14, 0.34, 0.19]))
    for k in range(3):
        tr.update([detect(model, pose, seed=k)], 0.1 * k, pose)
    rep = tr.update([detect(box_at(-0.01, 0.26, np.array([0.21, 0.21, 0.19])), pose, seed=6)], 1.0, pose)
    assert len(rep.created) == 1


def test_a_pushed_object_does_not_grow_by_small_steps() -> None:
    """A pushed can grew from 0.14 to 0.28 m along the stairs by small steps (gen-200-0016): each
    view a little past the model (smeared, misregistered points), the model their union. Here
    each view carries a tail 2 cm past the model's back: past its footprint at the push's start
    plus 5 cm, the model gives way to the view, cut to that size."""
    w = world()
    tr = Tracker(w, TrackingConfig(), CAMERA)
    pose = sensor_pose()
    oid, moved = _pushed(w, tr, pose, box_at(0.0), 0.2)
    footprint = w.get(oid).predicted_box.size[:2]  # type: ignore[union-attr]
    rng = np.random.default_rng(4)
    sizes = []
    for k in range(12):
        model = w.get(oid).predicted_box or w.get(oid).box
        pts = detect(moved, pose, seed=20 + k).points
        back = model.center + np.array([model.size[0] / 2 + 0.02, 0.0, 0.0])
        tail = back + rng.uniform(-0.01, 0.01, (40, 3)) * np.array([1.0, 8.0, 8.0])
        view = np.vstack([pts, tail])
        tr.update([Detection(stair_aligned_box(view, STAIRS)[0], view)], 1.0 + 0.1 * k, pose)
        sizes.append(float(w.get(oid).box.size[0]))
    assert max(sizes) > footprint[0] + 0.03  # it did creep
    assert (w.get(oid).box.size[:2] <= footprint + 0.05 + 1e-6).all(), sizes


def test_a_view_over_an_object_and_part_of_its_neighbour_is_split_before_any_push() -> None:
    """gen-200-0057: a can pushed beside a box, both tracked; a view holds the box and the near
    part of the can (too little of it for the merged-clusters split): the box keeps its size,
    the can's part goes to the can. A view past an object with no other object there is a face
    not seen before, and the model takes it."""
    w = world()
    tr = Tracker(w, TrackingConfig(), CAMERA)
    pose = sensor_pose()
    box, can = box_at(0.0), box_at(-0.21)
    for k in range(2):
        tr.update([detect(box, pose, seed=k), detect(can, pose, seed=10 + k)], 0.1 * k, pose)
    ids = {round(float(STAIRS.to_stair(o.box.center[None, :])[0, 1]), 1): o.id for o in w.objects()}
    box_id, can_id = ids[0.0], ids[-0.2]
    can_pts = detect(can, pose, seed=30).points
    part = can_pts[STAIRS.to_stair(can_pts)[:, 1] > -0.21 + 0.01]  # the can's half nearest the box
    pts = np.vstack([detect(box, pose, seed=31).points, part])
    tr.update([Detection(stair_aligned_box(pts, STAIRS)[0], pts)], 0.3, pose)
    assert abs(w.get(box_id).box.size[1] - box.size[1]) < 0.03
    assert len(w.objects()) == 2 and np.linalg.norm(w.get(can_id).box.center[:2] - can.center[:2]) < 0.05
    # the box's far side (no object there) 8 cm wider than it was seen: a face not seen before
    wider = OrientedBox(box.center + np.array([0.0, 0.04, 0.0]), box.size + np.array([0.0, 0.08, 0.0]), box.yaw)
    tr.update([detect(wider, pose, seed=32), detect(can, pose, seed=33)], 0.4, pose)
    assert w.get(box_id).box.size[1] > box.size[1] + 0.06


def test_a_pushed_object_found_8_cm_past_its_prediction_is_not_cut_into_a_phantom() -> None:
    """The object slid 8 cm farther than the foot pushed it: its view, as large as it was, is the
    object (no piece of it becomes a new object, which closed a push's approach on the dev seeds)."""
    w = world()
    tr = Tracker(w, TrackingConfig(), CAMERA)
    pose = sensor_pose()
    oid, predicted = _pushed(w, tr, pose, box_at(0.0), 0.2)
    slid = box_at(float(STAIRS.to_stair(predicted.center[None, :])[0, 1]) - 0.08)
    tr.update([detect(slid, pose, seed=7)], 1.0, pose)
    assert len(w.objects()) == 1
    assert np.linalg.norm(w.get(oid).box.center[:2] - slid.center[:2]) < 0.03
