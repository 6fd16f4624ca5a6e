"""Failure modes: off_staircase, predicted out of view (+ re-observation pose), lost after N frames."""

from __future__ import annotations

import math

import numpy as np
from tracking_scenes import CAMERA, STAIRS, box_at, detect, foot_at, primitive, sensor_pose, surface_cloud, world

from pedipush.perception.boxes import stair_aligned_box
from pedipush.tracking.detection import Detection
from pedipush.tracking.settings import TrackingConfig
from pedipush.tracking.tracker import Tracker, TrackingReport
from pedipush.world import ObjectStatus, OrientedBox, PrimitiveEnd, PushDirection

N = 5


def _tracked(pose: np.ndarray) -> tuple[Tracker, int]:
    w = world()
    tr = Tracker(w, TrackingConfig(lost_after_frames=N), CAMERA)
    for k in range(3):  # seen in 3 frames: a confirmed object
        tr.update([detect(box_at(0.0), pose, seed=k)], 0.1 * k, pose)
    (obj,) = w.objects()
    return tr, obj.id


def _push(tr: Tracker, oid: int, length: float, pushed: float, end: PrimitiveEnd) -> None:
    prim = primitive(tr.world.get(oid).box, PushDirection.RIGHT, length, end)
    tr.begin_push(oid, prim)
    for i in range(21):
        tr.contact(oid, foot_at(prim, pushed * i / 20))
    tr.end_push(oid)


def _frames(tr: Tracker, pose: np.ndarray, n: int, t0: float = 1.0) -> list[TrackingReport]:
    return [tr.update([], t0 + 0.1 * k, pose) for k in range(n)]


def test_pushed_past_open_edge_ends_off_staircase_reported_once() -> None:
    pose = sensor_pose()
    tr, oid = _tracked(pose)
    _push(tr, oid, 0.45, 0.55, PrimitiveEnd.EDGE)  # the foot follows through past the edge
    pred = tr.world.get(oid).predicted_box
    assert pred is not None and CAMERA.box_visible(pred, pose)  # where it would be is in view
    reps = _frames(tr, pose, 12)
    assert [bool(r.off_staircase) for r in reps].index(True) == N - 1
    assert sum(len(r.off_staircase) for r in reps) == 1 and not any(r.lost for r in reps)
    obj = tr.world.get(oid)
    assert obj.status is ObjectStatus.OFF_STAIRCASE and "open edge" in obj.status_reason


def test_blocked_push_not_redetected_is_lost_not_off_staircase() -> None:
    pose = sensor_pose()
    tr, oid = _tracked(pose)
    _push(tr, oid, 0.30, 0.30, PrimitiveEnd.COLLISION)  # stopped by a wall/object, not an edge
    reps = _frames(tr, pose, 10)
    assert sum(len(r.lost) for r in reps) == 1 and not any(r.off_staircase for r in reps)
    assert tr.world.get(oid).status is ObjectStatus.LOST


def test_predicted_out_of_view_asks_for_reobservation_pose() -> None:
    far, close = sensor_pose(0.3), sensor_pose(0.75)
    tr, oid = _tracked(far)
    _push(tr, oid, 0.45, 0.45, PrimitiveEnd.EDGE)
    pred = tr.world.get(oid).predicted_box
    assert pred is not None and not CAMERA.box_visible(pred, close)
    reps = _frames(tr, close, 3 * N)
    obj = tr.world.get(oid)
    assert obj.status is ObjectStatus.PREDICTED and "field of view" in obj.status_reason
    assert not any(r.lost or r.off_staircase for r in reps)
    req = tr.reobservation_request(oid)
    assert req is not None and sum(len(r.reobserve) for r in reps) == 1
    view = CAMERA.sensor_pose_at(req.x, req.y, req.yaw, 0.46)
    assert CAMERA.box_visible(pred, view, whole=True)
    assert STAIRS.to_stair([[req.x, req.y, 0.0]])[0, 0] < 0  # stands in front of the stairs
    # from there, vision confirms it under the same id
    truth = box_at(-0.45)
    rep = tr.update([detect(truth, view, seed=7)], 5.0, view)
    assert (oid, "iou") in rep.matched and len(tr.world.objects()) == 1
    assert tr.world.get(oid).status is ObjectStatus.VISIBLE
    assert tr.prediction_errors[oid][-1] <= 0.03 and tr.reobservation_request(oid) is None


def test_missing_for_n_frames_is_lost_once_and_found_again() -> None:
    pose = sensor_pose()
    tr, oid = _tracked(pose)
    reps = _frames(tr, pose, 2 * N)
    assert [i for i, r in enumerate(reps) if r.lost] == [N - 1]
    assert tr.world.get(oid).status is ObjectStatus.LOST
    assert "not detected for 5 frames" in reps[N - 1].lost[0][1]
    rep = tr.update([detect(box_at(0.0), pose, seed=3)], 9.0, pose)
    assert (oid, "iou") in rep.matched and tr.world.get(oid).status is ObjectStatus.VISIBLE


def test_a_cluster_seen_in_two_frames_then_missing_in_view_is_removed_as_a_phantom() -> None:
    """gen-100-0056 (development seeds): two pieces of a frame's bars, seen in a frame or two
    after a push and then never again, stayed in the world as lost obstacles and left the frame
    no stance. An object seen in fewer than ``confirm_frames`` frames, then missing in view for
    ``lost_after_frames``, is removed; a confirmed one is kept as lost (test above)."""
    pose = sensor_pose()
    w = world()
    tr = Tracker(w, TrackingConfig(lost_after_frames=N), CAMERA)
    for k in range(2):
        tr.update([detect(box_at(0.0), pose, seed=k)], 0.1 * k, pose)
    (obj,) = w.objects()
    reps = _frames(tr, pose, N)
    assert obj.id not in w and "a phantom" in reps[-1].lost[0][1]
    rep = tr.update([detect(box_at(0.0), pose, seed=3)], 9.0, pose)  # seen again: a new object
    assert len(rep.created) == 1


def test_out_of_view_object_is_never_lost() -> None:
    pose = sensor_pose()
    tr, oid = _tracked(pose)
    away = sensor_pose(yaw=math.pi)  # robot turned around
    reps = _frames(tr, away, 3 * N)
    assert not any(r.lost for r in reps) and tr.world.get(oid).status is ObjectStatus.VISIBLE


def test_tracker_serves_the_executor_port() -> None:
    from pedipush.planning.executor_ports import TrackerPort

    far, close = sensor_pose(0.3), sensor_pose(0.75)
    tr, oid = _tracked(far)
    port: TrackerPort = tr
    n0 = port.visual_update_count(oid)
    assert n0 == 2 and port.reobservation_pose(oid) is None  # creation + two visual updates
    _push(tr, oid, 0.45, 0.45, PrimitiveEnd.EDGE)
    _frames(tr, close, 2)
    pose = port.reobservation_pose(oid)
    req = tr.reobservation_request(oid)
    assert pose is not None and req is not None and (pose.x, pose.y, pose.yaw) == (req.x, req.y, req.yaw)
    assert port.visual_update_count(oid) == n0
    view = CAMERA.sensor_pose_at(pose.x, pose.y, pose.yaw, 0.46)
    tr.update([detect(box_at(-0.45), view, seed=4)], 6.0, view)
    assert port.visual_update_count(oid) == n0 + 1


def test_partial_view_icp_cannot_place_leaves_the_model_alone() -> None:
    """A sliver of the object (at the image border, behind a leg) that ICP rejects is matched but
    does not replace the object's box and cloud."""
    pose = sensor_pose()
    tr, oid = _tracked(pose)
    before = tr.world.get(oid)
    rng = np.random.default_rng(5)
    corner = before.box.center + np.array([0.0, before.box.size[1] / 2 - 0.04, 0.0])
    sliver = corner + rng.normal(0.0, 0.025, (300, 3)) * np.array([1.0, 0.6, 1.0])  # scattered: no fit
    rep = tr.update([Detection(stair_aligned_box(sliver, STAIRS)[0], sliver)], 1.0, pose)
    after = tr.world.get(oid)
    assert (oid, "partial") in rep.matched and oid in rep.icp_rejected and not rep.created
    assert np.allclose(after.box.center, before.box.center) and np.allclose(after.box.size, before.box.size)
    assert len(after.cloud) == len(before.cloud) and after.last_seen_s == 1.0


def test_piece_split_off_an_object_is_not_a_new_object() -> None:
    """DBSCAN splits a face strip off a box at a gap in the cloud: the strip, inside the tracked
    box, is a piece of it, not a second object."""
    pose = sensor_pose()
    tr, oid = _tracked(pose)
    box = tr.world.get(oid).box
    rng = np.random.default_rng(2)
    piece = box.center + np.array([0.0, box.size[1] / 2 - 0.02, 0.0]) + rng.uniform(-0.02, 0.02, (60, 3))
    dets = [detect(box_at(0.0), pose, seed=7), Detection(stair_aligned_box(piece, STAIRS)[0], piece)]
    rep = tr.update(dets, 1.0, pose)
    assert not rep.created and len(tr.world.objects()) == 1


def test_a_cluster_half_over_a_tracked_object_is_not_a_new_object() -> None:
    """gen-100-0011 (development seeds): a hollow frame tracked as one box was seen once more as a
    second cluster, its far bars and the riser behind them: 0.63 of the frame's footprint, half of
    it inside the frame's box, its centre just past the frame's far edge. It became a second
    object that took the push's way. Objects do not interpenetrate: it is a piece of the frame."""
    pose = sensor_pose()
    tr, oid = _tracked(pose)
    box = tr.world.get(oid).box
    rng = np.random.default_rng(3)
    extent = np.array([box.size[0] * 0.9, box.size[1] * 0.7, box.size[2]])  # 0.63 of the footprint
    centre = box.center + np.array([box.size[0] * 0.55, 0.0, 0.0])  # 44 % of it inside the box
    piece = centre + rng.uniform(-0.5, 0.5, (600, 3)) * extent
    dets = [detect(box_at(0.0), pose, seed=7), Detection(stair_aligned_box(piece, STAIRS)[0], piece)]
    rep = tr.update(dets, 1.0, pose)
    assert not rep.created and len(tr.world.objects()) == 1


def test_a_neighbour_a_few_cm_away_is_still_a_new_object() -> None:
    pose = sensor_pose()
    tr, _oid = _tracked(pose)
    rep = tr.update([detect(box_at(0.0), pose, seed=7), detect(box_at(0.23), pose, seed=8)], 1.0, pose)
    assert len(rep.created) == 1 and len(tr.world.objects()) == 2


def test_two_neighbours_merged_into_one_cluster_keep_their_own_boxes() -> None:
    """Two boxes 3 cm apart, seen apart first, then as one cluster (DBSCAN bridges the gap): the
    merged cluster is split between them; neither box grows over both, neither goes unseen."""
    pose = sensor_pose()
    w = world()
    tr = Tracker(w, TrackingConfig(lost_after_frames=N), CAMERA)
    left, right = box_at(0.115), box_at(-0.115)  # 0.2 m wide: 3 cm between them
    for k in range(2):
        tr.update([detect(left, pose, seed=k), detect(right, pose, seed=10 + k)], 0.1 * k, pose)
    a, b = (o.id for o in sorted(w.objects(), key=lambda o: -o.box.center[1]))
    sizes = {o.id: o.box.size.copy() for o in w.objects()}
    for k in range(N + 1):
        both = np.vstack([detect(left, pose, seed=20 + k).points, detect(right, pose, seed=40 + k).points])
        rep = tr.update([Detection(stair_aligned_box(both, STAIRS)[0], both)], 1.0 + 0.1 * k, pose)
        assert not rep.created and not rep.lost
        assert {oid for oid, _ in rep.matched} == {a, b}
    for oid, box in ((a, left), (b, right)):
        obj = w.get(oid)
        assert obj.status is ObjectStatus.VISIBLE
        assert np.linalg.norm(obj.box.center[:2] - box.center[:2]) < 0.02
        assert obj.box.size[1] < sizes[oid][1] + 0.02  # not grown over the neighbour


def _view(box: OrientedBox, pose: np.ndarray, seed: int) -> Detection:
    """Perception's detection of ``box`` from ``pose``: completed in depth when the camera is below its top."""
    pts = surface_cloud(box, pose, 2000, rng=np.random.default_rng(seed))
    return Detection(stair_aligned_box(pts, STAIRS, 0.0, sensor_z=float(pose[2, 3]))[0], pts)


def test_a_completed_depth_gives_way_to_the_depth_a_view_of_the_top_showed() -> None:
    """A box seen alternately from above its top (depth measured) and from below it (only the front
    face: perception completes the depth up to the tread's back, 0.28 m for a 0.12 m deep box)
    keeps the measured depth; before, the model jumped 7 cm back and forth with every other view.
    A box never seen from above keeps perception's guess."""
    true = box_at(0.0, x_stair=0.08, size=np.array([0.12, 0.36, 0.2]))
    high, low = sensor_pose(), sensor_pose(body_z=0.15)
    assert low[2, 3] < true.top_z < high[2, 3]
    w = world()
    tr = Tracker(w, TrackingConfig(), CAMERA)
    for k, pose in enumerate([high, low] * 4):
        view = _view(true, pose, k)
        if pose is low:
            assert view.box.size[0] > 0.25  # completed
        tr.update([view], 0.1 * k, pose)
        (obj,) = w.objects()
        assert obj.box.size[0] < 0.14, (k, obj.box.size)
        assert abs(obj.box.center[0] - true.center[0]) < 0.01, (k, obj.box.center)
    w = world()
    tr = Tracker(w, TrackingConfig(), CAMERA)
    for k in range(3):
        tr.update([_view(true, low, k)], 0.1 * k, low)
    (obj,) = w.objects()
    assert obj.box.size[0] > 0.25  # nothing measured its depth: the guess stands


def test_a_completed_view_of_far_bars_alone_keeps_the_model_front() -> None:
    """gen-100-0025 (development seeds): a hollow frame seen first as its front and far bars, then,
    the robot closer, as its far bars alone (the front bars below the tread nose). Perception
    completes each view's depth up to its lateral size behind its nearest face; the far bars'
    guess lay 20 cm behind the frame's, and the model grew from 0.28 to 0.55 m along the stairs.
    The guess is laid behind the model's front face instead."""
    low = sensor_pose(body_z=0.15)
    front = box_at(0.0, x_stair=0.02, size=np.array([0.02, 0.2, 0.2]))
    far = box_at(0.0, x_stair=0.09, size=np.array([0.02, 0.2, 0.2]))

    def view(boxes: list[OrientedBox], seed: int) -> Detection:
        rng = np.random.default_rng(seed)
        pts = np.vstack([surface_cloud(b, low, 1000, rng=rng) for b in boxes])
        return Detection(stair_aligned_box(pts, STAIRS, 0.0, sensor_z=float(low[2, 3]))[0], pts)

    w = world()
    tr = Tracker(w, TrackingConfig(), CAMERA)
    for k in range(3):
        tr.update([view([front, far], k)], 0.1 * k, low)
    (obj,) = w.objects()
    back0 = float(STAIRS.to_stair(obj.box.corners())[:, 0].max())
    alone = view([far], 9)
    assert float(STAIRS.to_stair(alone.box.corners())[:, 0].max()) > back0 + 0.05  # its own guess: further back
    for k in range(3):
        tr.update([view([far], 10 + k)], 1.0 + 0.1 * k, low)
    (obj,) = w.objects()
    assert float(STAIRS.to_stair(obj.box.corners())[:, 0].max()) < back0 + 0.02


def test_a_cluster_smaller_than_any_object_is_never_a_new_object() -> None:
    """gen-100-0059 (development seeds): a frame's lone corner bar, a 4 × 4 cm cluster 20 cm tall,
    became an object in the push's way. The smallest object the robot handles is a 12 cm can: a
    cluster under 8 cm along and across is a piece, never a new object; a 12 cm one is new."""
    pose = sensor_pose()
    w = world()
    tr = Tracker(w, TrackingConfig(), CAMERA)
    bar = detect(box_at(0.0, size=np.array([0.04, 0.04, 0.2])), pose, seed=1)
    assert not tr.update([bar], 0.0, pose).created and not w.objects()
    can = detect(box_at(0.0, size=np.array([0.12, 0.12, 0.2])), pose, seed=2)
    assert len(tr.update([can], 0.1, pose).created) == 1
