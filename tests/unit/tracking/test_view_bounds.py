"""Before any push, an object's model is bounded by what whole views of it show, and partial
views do not replace it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from tracking_scenes import CAMERA, STAIRS, box_at, detect, sensor_pose, world

import pedipush.tracking.tracker as tracker_mod
from pedipush.perception.boxes import stair_aligned_box
from pedipush.tracking.detection import Detection
from pedipush.tracking.settings import TrackingConfig
from pedipush.tracking.tracker import GROWTH_TOL_M, Tracker


def _view(points: np.ndarray) -> Detection:
    return Detection(stair_aligned_box(points, STAIRS)[0], points)


def test_foreign_points_behind_an_unpushed_object_do_not_grow_its_model() -> None:
    """gen-100-0025: a frame that stood still grew from 0.29 to 0.56 m along the stairs. Close up,
    views of its far bars alone (top unseen, depth a guess) were registered onto its near bars,
    and the model, the union of its views and its merged cloud, kept every smear. Here views
    without the box's top take in a strip of points 12 cm behind it (a riser, an object behind):
    the model stays within the footprint the whole, measured views showed plus GROWTH_TOL_M,
    and the strip is shed from its cloud."""
    w = world()
    tr = Tracker(w, TrackingConfig(), CAMERA)
    pose = sensor_pose()
    box = box_at(0.0)
    for k in range(4):
        tr.update([detect(box, pose, seed=k)], 0.1 * k, pose)
    (obj,) = w.objects()
    clean = obj.box.size[:2].copy()
    rng = np.random.default_rng(3)
    back = box.center + np.array([box.size[0] / 2 + 0.12, 0.0, 0.0])
    for k in range(4):
        pts = detect(box, pose, seed=20 + k).points
        sides = pts[pts[:, 2] < box.top_z - 0.02]  # the top face unseen
        strip = back + rng.uniform(-1.0, 1.0, (150, 3)) * np.array([0.01, 0.08, 0.06])
        tr.update([_view(np.vstack([sides, strip]))], 1.0 + 0.1 * k, pose)
    grown = w.get(obj.id)
    assert (grown.box.size[:2] <= clean + GROWTH_TOL_M + 1e-6).all(), (grown.box.size, clean)
    x_back = float(STAIRS.to_stair(grown.cloud)[:, 0].max())
    assert x_back < float(STAIRS.to_stair(back[None, :])[0, 0]) - 0.05  # the strip was shed


def test_a_view_of_part_of_an_unpushed_object_does_not_replace_its_model(monkeypatch: pytest.MonkeyPatch) -> None:
    """gen-100-0028: close up, the box's top left the image and the raised leg hid part of its
    face; ICP could not place those views, and each replaced the model: a 0.28 m box shrank to
    0.13 m before its push. Here the view misses the box's right 6 cm, and ICP rejects it: the
    model keeps its size. A view that ICP rejects beside the model still replaces it."""
    real = tracker_mod.merge_cloud

    def reject(model, new, seed, cfg, in_view=None):  # type: ignore[no-untyped-def]
        r = real(model, new, seed, cfg, in_view)
        return replace(r, accepted=False, cloud=np.asarray(new))

    w = world()
    tr = Tracker(w, TrackingConfig(), CAMERA)
    pose = sensor_pose()
    box = box_at(0.0)
    for k in range(4):
        tr.update([detect(box, pose, seed=k)], 0.1 * k, pose)
    (obj,) = w.objects()
    size = obj.box.size.copy()
    pts = detect(box, pose, n=4000, seed=9).points
    local = STAIRS.to_stair(pts) - STAIRS.to_stair(box.center[None, :])[0]
    part = pts[local[:, 1] > -0.04]  # its right 6 cm hidden (the raised leg)
    monkeypatch.setattr(tracker_mod, "merge_cloud", reject)
    for k in range(5):
        tr.update([_view(part)], 1.0 + 0.1 * k, pose)
    assert np.allclose(w.get(obj.id).box.size, size, atol=0.02), (w.get(obj.id).box.size, size)
    moved = detect(box_at(0.12), pose, seed=11)
    tr.update([moved], 2.0, pose)
    assert np.allclose(w.get(obj.id).box.center, moved.box.center, atol=0.01)


def test_a_view_whose_image_cuts_the_object_keeps_the_model_past_the_border() -> None:
    """gen-100-0024: as the robot came closer, a 0.28 m can's top left the image; each view
    replaced the model's points near its own (cut) top edge, and over 45 frames the model shrank
    to 0.08 m tall. Only what the camera could see is replaced: here the image's border cuts the
    can lower in every frame, and the model keeps its top throughout."""
    w = world()
    tr = Tracker(w, TrackingConfig(), CAMERA)
    box = box_at(0.0, size=np.array([0.12, 0.12, 0.4]))
    far = sensor_pose()
    for k in range(4):
        tr.update([detect(box, far, seed=k)], 0.1 * k, far)
    (obj,) = w.objects()
    top = obj.box.top_z
    cut, tops = 0, []
    for k, x in enumerate(np.arange(0.62, 0.72, 0.0025)):  # closer and closer
        pose = sensor_pose(float(x))
        pts = detect(box, pose, n=4000, seed=10 + k).points
        seen = pts[CAMERA.in_view(pts, pose)]
        cut += float(seen[:, 2].max()) < top - 0.03
        tr.update([_view(seen)], 1.0 + 0.1 * k, pose)
        tops.append(w.get(obj.id).box.top_z)
    assert cut >= 20
    assert np.abs(np.array(tops) - top).max() < 0.01, np.round(np.array(tops) - top, 3)
