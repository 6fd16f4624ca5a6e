"""Regression tests for the H9 perception fixes: empty steps, object faces vs risers, touching objects."""

from __future__ import annotations

import math

import numpy as np
from synthetic_stairs import staircase

from pedipush.perception.clutter import _split_at_height_step
from pedipush.perception.settings import PerceptionConfig
from pedipush.perception.stairs.measurement import StairMeasurement
from pedipush.perception.stairs.risers import Riser, one_per_index
from pedipush.perception.stairs.sides import _extent, _top_step, measure_sides

CFG = PerceptionConfig()


def _riser(u: float, index: int, width: float) -> Riser:
    return Riser(u, -width / 2, width / 2, 0.0, 0.15, np.zeros(10, dtype=np.int64), index=index)


def test_steps_without_points_give_no_measurement() -> None:
    """The dry run once raised ``max() arg is an empty sequence`` here: no points near any step."""
    pts = np.column_stack([np.full(200, 5.0), np.linspace(-1, 1, 200), np.full(200, 3.0)])
    nrm = np.tile([0.0, 0.0, 1.0], (200, 1))
    u, v, z = pts[:, 0], pts[:, 1], pts[:, 2]
    m = measure_sides(pts, nrm, u, v, z, 0.0, 0.0, 0.17, 0.3, 0.3, 1.0, {}, [], 2, None, CFG, None, {})
    assert m is None


def test_object_face_is_not_taken_for_a_riser() -> None:
    """Two rocks' fronts on tread 2 (wide, index 3 by height) compete with the true riser 3."""
    risers = [_riser(1.373, 1, 1.0), _riser(1.645, 2, 1.0), _riser(1.726, 3, 1.0), _riser(1.906, 3, 0.6)]
    best = one_per_index(risers, CFG)
    assert [r.index for r in best] == [1, 2, 3]
    assert math.isclose(best[2].u, 1.906)
    # without competition the widest (only) plane per index is kept
    assert [r.u for r in one_per_index(risers[:3], CFG)] == [1.373, 1.645, 1.726]


def _top_faces(y0: float, y1: float, top: float, rng: np.random.Generator) -> np.ndarray:
    n = 400
    y = rng.uniform(y0, y1, n)
    z = np.where(rng.random(n) < 0.5, top, rng.uniform(0.34, top, n))
    return np.column_stack([rng.uniform(0.65, 0.8, n), y, z])


def test_touching_objects_of_different_heights_are_split() -> None:
    st = staircase(yaw=0.0, width=1.6, origin=(0.0, 0.0))
    rng = np.random.default_rng(3)
    pair = np.vstack([_top_faces(-0.36, 0.0, 0.60, rng), _top_faces(0.025, 0.39, 0.51, rng)])
    parts = _split_at_height_step(pair, st)
    assert len(parts) == 2
    ys = sorted(float(np.median(st.to_stair(p)[:, 1])) for p in parts)
    assert ys[0] < 0.0 < ys[1]
    # one wide object with a flat top stays one cluster
    assert len(_split_at_height_step(_top_faces(-0.45, 0.45, 0.6, rng), st)) == 1


def test_edge_extent_ignores_stray_mixed_pixels() -> None:
    rng = np.random.default_rng(4)
    v = np.concatenate([rng.uniform(-0.6, 0.6, 1500), rng.uniform(0.6, 0.66, 15)])
    lo, hi = _extent(v)
    assert abs(lo + 0.6) < 0.01 and abs(hi - 0.6) < 0.01
    assert np.percentile(v, 99.5) > 0.61  # the plain percentile is pulled out by the strays


def test_noisy_far_tread_is_not_a_landing() -> None:
    """A far top tread smeared by stereo noise along the rays must not be read as the landing."""
    rng = np.random.default_rng(5)
    n, run, h = 5, 0.3, 0.9
    x = rng.uniform((n - 1) * run, n * run, 800) + rng.normal(0, 0.05, 800)
    v = rng.uniform(-0.5, 0.5, 800)
    z = np.full(800, h)
    pose = np.eye(4)
    pose[:3, 3] = (-1.5, 0.0, 0.7)  # ~3 m away: σ ≈ 5 cm
    pts = np.column_stack([x, v, z])
    assert _top_step(pts, x, v, z, h, (-0.5, 0.5), n, run, pose, CFG) is None
    landing = np.concatenate([x, rng.uniform(n * run, n * run + 0.8, 800)])
    vl, zl = np.concatenate([v, v]), np.concatenate([z, z])
    pl = np.column_stack([landing, vl, zl])
    assert _top_step(pl, landing, vl, zl, h, (-0.5, 0.5), n, run, pose, CFG) == n


def _treads(v_lo: float, v_hi: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Points on treads 1-3 (u0 = 1.0, run 0.3, rise 0.17, yaw 0) between laterals v_lo and v_hi."""
    parts = [
        np.column_stack(
            [
                rng.uniform(1.0 + (i - 1) * 0.3 + 0.04, 1.0 + i * 0.3 - 0.04, 600),
                rng.uniform(v_lo, v_hi, 600),
                np.full(600, i * 0.17),
            ]
        )
        for i in (1, 2, 3)
    ]
    pts = np.vstack(parts)
    return pts, np.tile([0.0, 0.0, 1.0], (len(pts), 1))


def _measure(pts: np.ndarray, nrm: np.ndarray, prior: StairMeasurement | None) -> StairMeasurement:
    m = measure_sides(
        pts, nrm, pts[:, 0], pts[:, 1], pts[:, 2], 0.0, 0.0, 0.17, 0.3, 0.3, 1.0, {}, [], 3, None, CFG, prior, {}
    )
    assert m is not None
    return m


def test_an_open_edge_inside_the_known_staircase_is_a_cut_view_not_an_edge() -> None:
    """gen-100-0017 (development seeds): close up, the camera's field of view crosses the treads
    diagonally and an object hides the tread behind it; the treads' visible ends were taken for
    the staircase's edge, and fused frame by frame a 1.05 m staircase narrowed to 0.6 m and its
    centre line moved 23 cm. A 1.0 m staircase (laterals ±0.5) known from earlier frames, seen
    cut at +0.1: the cut side is unseen (no width, no wall vote) and the centre line stays on
    the known one, placed from the edge that was seen. Without the prior the same view measures
    0.6 m; an edge 3 cm inside the known one is still measured."""
    rng = np.random.default_rng(0)
    full = _measure(*_treads(-0.5, 0.5, rng), None)
    assert math.isclose(full.width_m, 1.0, abs_tol=0.02)
    cut_pts, cut_nrm = _treads(-0.5, 0.1, rng)
    assert math.isclose(_measure(cut_pts, cut_nrm, None).width_m, 0.6, abs_tol=0.02)  # the cut, taken as an edge
    m = _measure(cut_pts, cut_nrm, full)
    assert math.isnan(m.width_m)
    assert not m.left.in_view and m.left.wall is None
    assert m.right.in_view
    assert abs(float(m.origin[1]) - float(full.origin[1])) < 0.02  # the centre line stays
    near = _measure(*_treads(-0.5, 0.47, rng), full)
    assert math.isclose(near.width_m, 0.97, abs_tol=0.02)
