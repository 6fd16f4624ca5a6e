"""The float32 stereo noise model (16-bit draws) has the statistics of the float64 original (the reference here)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from sim_backend.camera_depth import MAX_RANGE_M, MIN_RANGE_M
from sim_backend.camera_noise import DRAW_LEVELS, ZED_BASELINE_M, StereoNoise, normal_levels

W, H, F = 320, 180, 150.0
SIGMA_PX, DROPOUT, FLYING = 0.2, 0.05, 0.5
FRAMES = 6


def _reference(
    z_true: np.ndarray, rng: np.random.Generator, flying_prob: float = FLYING, dropout: float = DROPOUT
) -> tuple[np.ndarray, np.ndarray]:
    """The camera's noise model before it was vectorised in float32 (float64, inf = no hit)."""
    img = z_true.reshape(H, W)
    z = z_true
    if flying_prob > 0:
        src = np.where(np.isfinite(img), img, -np.inf)
        far = np.full_like(img, -np.inf)
        for dst, nb in (
            (far[:, :-1], src[:, 1:]),
            (far[:, 1:], src[:, :-1]),
            (far[:-1, :], src[1:, :]),
            (far[1:, :], src[:-1, :]),
        ):
            np.maximum(dst, nb, out=dst)
        jump = (far - img).ravel()
        edge = np.flatnonzero(np.isfinite(img).ravel() & (jump > np.maximum(0.05, 0.05 * img.ravel())))
        fly = edge[rng.random(len(edge)) < flying_prob]
        alpha = 0.5 * rng.random(len(fly))
        near, far_z = z_true[fly], z_true[fly] + jump[fly]
        z = z_true.copy()
        z[fly] = 1.0 / ((1 - alpha) / near + alpha / far_z)
    valid = (z >= MIN_RANGE_M) & (z <= MAX_RANGE_M)
    idx = np.flatnonzero(valid)
    disp = F * ZED_BASELINE_M / z[idx]
    disp += rng.normal(0.0, SIGMA_PX, len(idx))
    keep = (disp > 0) & (rng.random(len(idx)) >= dropout)
    return idx[keep], F * ZED_BASELINE_M / disp[keep]


def _scene() -> np.ndarray:
    """A depth image with a near box on a far wall, a floor ramp, holes and out-of-range parts (inf = no hit)."""
    v, u = np.mgrid[0:H, 0:W].astype(np.float64)
    z = 2.0 + 6.0 * u / W  # slanted wall 2–8 m
    z[v > 120] = 1.0 + (H - v[v > 120]) / 20  # floor rows: 1–4 m
    z[40:100, 100:180] = 1.2  # a box in front: depth edges all round
    z[10:30, 250:300] = np.inf  # no surface
    z[150:170, 10:40] = 0.2  # too close
    z[0:8, :] = 25.0  # too far
    return z.ravel()


def _run_new(z: np.ndarray, seed: int, **kw: float) -> list[tuple[np.ndarray, np.ndarray]]:
    noise = StereoNoise(
        W,
        H,
        F,
        np.random.default_rng(seed),
        disparity_noise_px=SIGMA_PX,
        dropout=kw.get("dropout", DROPOUT),
        flying_prob=kw.get("flying_prob", FLYING),
    )
    z32 = np.where(np.isfinite(z), z, 0).astype(np.float32)
    return [tuple(a.copy() for a in noise.measure(z32)) for _ in range(FRAMES)]  # type: ignore[misc]


def _run_ref(z: np.ndarray, seed: int, **kw: float) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    return [_reference(z, rng, **kw) for _ in range(FRAMES)]


def _edges(z: np.ndarray) -> np.ndarray:
    img = np.where(np.isfinite(z), z, -np.inf).reshape(H, W)
    far = np.full_like(img, -np.inf)
    far[:, :-1] = np.maximum(far[:, :-1], img[:, 1:])
    far[:, 1:] = np.maximum(far[:, 1:], img[:, :-1])
    far[:-1, :] = np.maximum(far[:-1, :], img[1:, :])
    far[1:, :] = np.maximum(far[1:, :], img[:-1, :])
    with np.errstate(invalid="ignore"):  # inf − inf where there is no surface
        return (np.isfinite(img) & (far - img > np.maximum(0.05, 0.05 * img))).ravel()


def _summary(z: np.ndarray, frames: list[tuple[np.ndarray, np.ndarray]]) -> dict[str, np.ndarray | float]:
    edge = _edges(z)
    sigma = z * z * SIGMA_PX / (F * ZED_BASELINE_M)
    normed, moved, counts, edge_err = [], [], [], []
    for idx, zm in frames:
        zm = zm.astype(np.float64)
        counts.append(len(idx))
        e = edge[idx]
        normed.append((zm[~e] - z[idx][~e]) / sigma[idx][~e])
        err = (zm[e] - z[idx][e]) / sigma[idx][e]
        edge_err.append(err)
        moved.append(float((err > 5).mean()))
    return {
        "count": float(np.mean(counts)),
        "normed": np.concatenate(normed),
        "moved": float(np.mean(moved)),
        "edge_err": np.concatenate(edge_err),
    }


def test_noise_statistics_match_the_reference_model() -> None:
    z = _scene()
    new_frames, ref_frames = _run_new(z, 7), _run_ref(z, 8)
    assert all(zm.dtype == np.float32 for _, zm in new_frames)
    assert np.array_equal(_run_new(z, 7)[0][1], new_frames[0][1])  # a seed gives the same frames
    new, ref = _summary(z, new_frames), _summary(z, ref_frames)
    in_range = ((z >= MIN_RANGE_M) & (z <= MAX_RANGE_M)).sum()
    print(
        f"points/frame new {new['count']:.0f} ref {ref['count']:.0f} (in range {in_range}); "
        f"normalised error new {np.mean(new['normed']):+.3f}±{np.std(new['normed']):.3f} "
        f"ref {np.mean(ref['normed']):+.3f}±{np.std(ref['normed']):.3f}; "
        f"edge pixels moved > 5σ new {new['moved']:.3f} ref {ref['moved']:.3f}"
    )
    # holes + dropout: the same share of pixels becomes points (binomial sd ≈ 0.1 % of the count)
    assert new["count"] == pytest.approx(ref["count"], rel=0.01)
    assert new["count"] == pytest.approx(in_range * (1 - DROPOUT), rel=0.01)
    # disparity noise: same distribution of the normalised depth error off the edges (noise in
    # disparity space biases depth a little: E[f·b/(d + ε)] > z, about σd/d in units of σz)
    for s in (new, ref):
        assert abs(np.mean(s["normed"])) < 0.1 and np.std(s["normed"]) == pytest.approx(1.0, abs=0.03)
    assert np.mean(new["normed"]) == pytest.approx(np.mean(ref["normed"]), abs=0.01)
    assert np.std(new["normed"]) == pytest.approx(np.std(ref["normed"]), abs=0.01)
    ks = stats.ks_2samp(new["normed"], ref["normed"])
    assert ks.pvalue > 1e-3, ks
    # flying pixels: the same share of edge pixels pulled towards the far side, same error spread
    assert 0.2 < ref["moved"] < 0.5
    assert new["moved"] == pytest.approx(ref["moved"], abs=0.03)
    ks_edge = stats.ks_2samp(new["edge_err"], ref["edge_err"])
    assert ks_edge.pvalue > 1e-3, ks_edge


def test_the_quantised_normal_draw_is_a_unit_normal_to_its_resolution() -> None:
    q = normal_levels()
    assert len(q) == DRAW_LEVELS and np.all(np.diff(q) > 0)
    assert np.allclose(q, -q[::-1]) and abs(np.mean(q)) < 1e-12
    assert np.mean(q * q) == pytest.approx(1.0, abs=1e-12)
    assert 4.3 < q[-1] < 4.4  # the tail it cannot draw: 1.5e-5 of the mass
    # equiprobable levels at the normal's quantiles: the CDF is met to within one level
    cdf = stats.norm.cdf(q)
    assert np.max(np.abs(cdf - (np.arange(DRAW_LEVELS) + 0.5) / DRAW_LEVELS)) < 1.0 / DRAW_LEVELS


def test_dropout_share_and_bounds() -> None:
    z = np.full(W * H, 2.0, dtype=np.float32)
    for dropout in (0.0, 0.02, 0.3, 1.0):
        noise = StereoNoise(
            W, H, F, np.random.default_rng(1), disparity_noise_px=SIGMA_PX, dropout=dropout, flying_prob=0.0
        )
        kept = np.mean([len(noise.measure(z)[0]) for _ in range(3)]) / len(z)
        assert kept == pytest.approx(1 - dropout, abs=4 * np.sqrt(dropout * (1 - dropout) / (3 * len(z))) + 1e-9)
    with pytest.raises(ValueError, match="dropout"):
        StereoNoise(W, H, F, np.random.default_rng(1), disparity_noise_px=SIGMA_PX, dropout=1.5, flying_prob=0.0)


def test_without_flying_pixels_and_dropout_every_in_range_pixel_is_measured() -> None:
    z = _scene()
    frames = _run_new(z, 3, flying_prob=0.0, dropout=0.0)
    in_range = np.flatnonzero((z >= MIN_RANGE_M) & (z <= MAX_RANGE_M))
    for idx, zm in frames:
        assert np.array_equal(idx, in_range)
        assert zm.dtype == np.float32 and np.all(zm > 0)
    # buffers are reused: a frame's arrays are valid until the next call (the renderer copies them out)
    noise = StereoNoise(W, H, F, np.random.default_rng(0), disparity_noise_px=SIGMA_PX, dropout=0.0, flying_prob=0.0)
    z32 = np.where(np.isfinite(z), z, 0).astype(np.float32)
    a = noise.measure(z32)[1].copy()
    b = noise.measure(z32)[1]
    assert not np.array_equal(a, b)  # fresh noise each frame
